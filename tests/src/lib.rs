//! Cross-crate and multi-process tests of the whole system; the tests live under
//! `tests/tests/`, and this library holds what the multi-process ones share: finding
//! the launcher binary and running it with a time bound while reading its log, and
//! [`hosts`], two "hosts" on this machine for the network tests.

pub mod hosts;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The `launcher` binary of this build, which `cargo test --workspace` builds next to
/// the test executables (a test crate cannot name another package's binary directly).
///
/// # Panics
/// If it is not there, saying how to build it.
pub fn launcher_binary() -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its own path");
    let dir = exe.parent().and_then(|deps| deps.parent()).expect("tests run from target/<profile>/deps");
    let launcher = dir.join("launcher");
    assert!(
        launcher.exists(),
        "{} is missing; run the tests with `cargo test --workspace --release`, which builds it",
        launcher.display()
    );
    launcher
}

/// A launcher process whose stderr is collected line by line as it runs.
pub struct Running {
    child: Child,
    lines: Arc<Mutex<Vec<String>>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Running {
    /// Starts the launcher with `args`.
    ///
    /// # Panics
    /// If it cannot start.
    pub fn start(args: &[&str]) -> Self {
        Self::start_with_env(args, &[])
    }

    /// Starts the launcher with `args` and the environment variables `env` added.
    ///
    /// # Panics
    /// If it cannot start.
    pub fn start_with_env(args: &[&str], env: &[(&str, &std::ffi::OsStr)]) -> Self {
        let mut command = Command::new(launcher_binary());
        command.args(args).envs(env.iter().copied());
        Self::spawn(command)
    }

    /// Starts `command` (one that runs the launcher, perhaps through `ip netns exec`).
    ///
    /// # Panics
    /// If it cannot start.
    pub fn spawn(mut command: Command) -> Self {
        let mut child = command
            .env("IOX2_LOG_LEVEL", "Error")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the launcher starts");
        let stderr = child.stderr.take().expect("stderr is piped");
        let lines = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&lines);
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                sink.lock().expect("no reader panics").push(line);
            }
        });
        Self { child, lines, reader: Some(reader) }
    }

    /// The stderr lines so far.
    pub fn lines(&self) -> Vec<String> {
        self.lines.lock().expect("no reader panics").clone()
    }

    /// Waits until a stderr line satisfies `find`, returning what it found.
    ///
    /// # Panics
    /// After `limit`, or if the launcher exits first.
    pub fn wait_for<T>(&mut self, limit: Duration, find: impl Fn(&str) -> Option<T>) -> T {
        let deadline = Instant::now() + limit;
        loop {
            if let Some(found) = self.lines().iter().find_map(|line| find(line)) {
                return found;
            }
            assert!(Instant::now() < deadline, "no such line within {limit:?}:\n{}", self.lines().join("\n"));
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!("the launcher ended ({status}) first:\n{}", self.lines().join("\n"));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The launcher's pid.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Sends the launcher SIGINT, as Ctrl-C would.
    ///
    /// # Panics
    /// If the signal cannot be sent.
    pub fn interrupt(&self) {
        let sent = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
        assert!(sent.is_ok_and(|s| s.success()), "kill -INT {}", self.child.id());
    }

    /// Kills the launcher (SIGKILL), as a crash would, and reaps it.
    pub fn kill(&mut self) {
        drop(self.child.kill());
        drop(self.child.wait());
    }

    /// Waits for the exit, killing the launcher after `limit`; returns the status and
    /// all of stderr.
    ///
    /// # Panics
    /// If the launcher ran past `limit`.
    pub fn finish(mut self, limit: Duration) -> (ExitStatus, String) {
        let deadline = Instant::now() + limit;
        let status = loop {
            if let Some(status) = self.child.try_wait().expect("the child can be waited for") {
                break status;
            }
            if Instant::now() > deadline {
                // Killing is the cleanup; the launcher's children follow within their
                // heartbeat timeout.
                drop(self.child.kill());
                drop(self.child.wait());
                panic!("the launcher ran past {limit:?}:\n{}", self.lines().join("\n"));
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        if let Some(reader) = self.reader.take() {
            drop(reader.join());
        }
        (status, self.lines().join("\n"))
    }
}

impl Drop for Running {
    /// A test that fails while the launcher runs kills it, so nothing outlives the test
    /// for longer than the heartbeat timeout of its processes.
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            self.kill();
        }
    }
}

/// The arguments of a small, fast MountainCar run into `run`: `episodes` episodes, a
/// 16-unit network, validations of `validation[1]` episodes every `validation[0]`;
/// callers add the mode (`--actors 2`, `--single-process`) and anything else.
pub fn small_run<'a>(run: &'a str, episodes: &'a str, validation: [&'a str; 2]) -> Vec<&'a str> {
    vec![
        "--env",
        "mountaincar-v1",
        "--episodes",
        episodes,
        "--hidden",
        "16",
        "--batch-size",
        "32",
        "--memory-size",
        "5000",
        "--validation-interval",
        validation[0],
        "--validation-episodes",
        validation[1],
        "--quiet",
        "--run-dir",
        run,
    ]
}

impl Running {
    /// The pid in the first line that starts with `marker`, as in "learner started (pid 42)".
    ///
    /// # Panics
    /// As [`Running::wait_for`].
    pub fn started_pid(&mut self, limit: Duration, marker: &str) -> u32 {
        self.wait_for(limit, |line| line.starts_with(marker).then(|| number_after(line, "(pid ")).flatten())
    }

    /// The run id the launcher names in its "run ID: ..." line.
    ///
    /// # Panics
    /// As [`Running::wait_for`].
    pub fn run_id(&mut self, limit: Duration) -> String {
        self.wait_for(limit, |line| {
            line.strip_prefix("run ").map(|l| l.split(':').next().unwrap_or(l).to_owned())
        })
    }
}

/// Sends SIGKILL to `pid`.
///
/// # Panics
/// If the signal cannot be sent.
pub fn kill(pid: u32) {
    signal(pid, "-9");
}

/// A process stopped with SIGSTOP; it goes on (SIGCONT) when this is dropped, so a failing
/// test leaves no stopped process behind.
pub struct Paused(u32);

impl Paused {
    /// Stops `pid` until the returned guard is dropped.
    ///
    /// # Panics
    /// If the signal cannot be sent.
    pub fn pause(pid: u32) -> Self {
        signal(pid, "-STOP");
        Self(pid)
    }
}

impl Drop for Paused {
    /// Without a check: the process may be gone, and a panic here, while a failing test
    /// unwinds, would abort every test of the binary.
    fn drop(&mut self) {
        drop(Command::new("kill").args(["-CONT", &self.0.to_string()]).status());
    }
}

fn signal(pid: u32, signal: &str) {
    let sent = Command::new("kill").args([signal, &pid.to_string()]).status();
    assert!(sent.is_ok_and(|s| s.success()), "kill {signal} {pid}");
}

/// The number after `marker` in `line`, e.g. the pid in "actor 1 started (pid 42)".
pub fn number_after(line: &str, marker: &str) -> Option<u32> {
    let rest = &line[line.find(marker)? + marker.len()..];
    rest.split(|c: char| !c.is_ascii_digit()).next()?.parse().ok()
}

/// True while a process with `pid` exists (and is not a zombie).
pub fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .is_ok_and(|stat| stat.rsplit(')').next().is_some_and(|rest| !rest.trim_start().starts_with('Z')))
}

/// Says that a test cannot run here, and why: a failure where `CI` is set (CI runs as
/// root, with `mount` and `useradd`, so every test must run there), a loud note on stderr
/// elsewhere, where the caller then ends without checking anything.
///
/// # Panics
/// Where `CI` is set.
pub fn cannot_run(reason: &str) {
    assert!(std::env::var_os("CI").is_none(), "this test must run in CI, and cannot: {reason}");
    eprintln!("NOT RUN (it runs in CI, where `CI` is set): {reason}");
}

/// The Python of a virtual environment with `packages` (none: the standard library alone)
/// installed from PyPI, made (once,
/// under the build's target directory, shared by the tests that ask) for tests that check
/// files with the tools users read them with; `None`, said as [`cannot_run`] says it,
/// where no environment can be made (no `python3 -m venv`, no registry).
///
/// # Panics
/// Where `CI` is set and the environment cannot be made.
pub fn python_with(packages: &[&str]) -> Option<PathBuf> {
    let exe = std::env::current_exe().expect("the test knows its own path");
    let target = exe.ancestors().nth(3).expect("tests run from target/<profile>/deps").to_owned();
    let venv = target.join("python-venv");
    std::fs::create_dir_all(&target).ok()?;
    // One test at a time makes or extends it; the others wait here.
    let lock = std::fs::File::create(target.join("python-venv.lock")).ok()?;
    lock.lock().ok()?;
    let python = venv.join("bin").join("python");
    if !python.exists() {
        let made = Command::new("python3").args(["-m", "venv"]).arg(&venv).output();
        if !made.as_ref().is_ok_and(|out| out.status.success()) {
            cannot_run(&format!("python3 -m venv {} failed: {made:?}", venv.display()));
            return None;
        }
    }
    if packages.is_empty() {
        return Some(python);
    }
    let installed = Command::new(&python)
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"])
        .args(packages)
        .output();
    match installed {
        Ok(out) if out.status.success() => Some(python),
        other => {
            cannot_run(&format!("pip install {packages:?} failed: {other:?}"));
            None
        }
    }
}
