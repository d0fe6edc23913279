//! Two "hosts" on one machine for the network tests: two network namespaces joined by a
//! veth pair, addresses only inside them, and each host's processes with their own
//! `/dev/shm` and iceoryx2 root (a private mount namespace with a tmpfs, and their own
//! `XDG_RUNTIME_DIR`), so the network is the only path between them. Everything is named
//! by the test's pid and a counter, and removed when the [`TwoHosts`] is dropped: the
//! namespaces' processes killed, the namespaces (and with them the veth pair) deleted.

use std::os::unix::fs::DirBuilderExt;
use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};

use crate::{Running, launcher_binary};

/// Tells the pairs of one test binary apart.
static PAIRS: AtomicU32 = AtomicU32::new(0);

/// Two hosts and the link between them.
pub struct TwoHosts {
    namespaces: [String; 2],
    interfaces: [String; 2],
    addresses: [String; 2],
    /// Per host: its `XDG_RUNTIME_DIR`, which holds its iceoryx2 root.
    runtime_dirs: [PathBuf; 2],
}

/// Runs `ip` with `args`; the error names the command and what it printed.
fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip").args(args).output().map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

impl TwoHosts {
    /// Makes the two hosts: host 0 at `10.<a>.<b>.1`, host 1 at `.2`, in a /24 of their
    /// own; an error (nothing left behind) where namespaces cannot be made (not root).
    ///
    /// # Errors
    /// The first `ip` command that failed.
    pub fn new() -> Result<Self, String> {
        let pair = PAIRS.fetch_add(1, Ordering::Relaxed);
        let id = format!("{}x{pair}", std::process::id() % 100_000);
        let namespaces = [format!("rls-{id}-a"), format!("rls-{id}-b")];
        // Interface names are at most 15 bytes.
        let interfaces = [format!("rv{id}a"), format!("rv{id}b")];
        let subnet = (std::process::id() % 200 + 20, pair % 250 + 1);
        let addresses = [1, 2].map(|host| format!("10.{}.{}.{host}", subnet.0, subnet.1));
        let base = std::env::temp_dir().join(format!("rls-hosts-{id}"));
        let runtime_dirs = [base.join("a"), base.join("b")];
        let hosts = Self { namespaces, interfaces, addresses, runtime_dirs };
        // From here on, a failure drops `hosts`, which removes what was made.
        for dir in &hosts.runtime_dirs {
            std::fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(dir)
                .map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        for ns in &hosts.namespaces {
            ip(&["netns", "add", ns])?;
        }
        let [va, vb] = &hosts.interfaces;
        ip(&["link", "add", va, "type", "veth", "peer", "name", vb])?;
        for k in 0..2 {
            let (ns, interface) = (&hosts.namespaces[k], &hosts.interfaces[k]);
            ip(&["link", "set", interface, "netns", ns])?;
            ip(&["-n", ns, "addr", "add", &format!("{}/24", hosts.addresses[k]), "dev", interface])?;
            ip(&["-n", ns, "link", "set", interface, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(hosts)
    }

    /// Host `host`'s address on the link.
    pub fn address(&self, host: usize) -> &str {
        &self.addresses[host]
    }

    /// The launcher with `args` on host `host`, in its namespace, with its own shared
    /// memory.
    pub fn launcher(&self, host: usize, args: &[&str]) -> Running {
        let mut command = Command::new("ip");
        command
            .args(["netns", "exec", &self.namespaces[host]])
            .args(["unshare", "--ipc", "--mount", "--propagation", "private", "--"])
            .args(["sh", "-c", "mount -t tmpfs rls-shm /dev/shm && exec \"$0\" \"$@\""])
            .arg(launcher_binary())
            .args(args)
            .env("XDG_RUNTIME_DIR", &self.runtime_dirs[host]);
        Running::spawn(command)
    }

    /// Takes host 0's side of the link down (a partition) or up again.
    ///
    /// # Panics
    /// If `ip` fails.
    pub fn set_link(&self, up: bool) {
        let state = if up { "up" } else { "down" };
        ip(&["-n", &self.namespaces[0], "link", "set", &self.interfaces[0], state]).unwrap();
    }

    /// What these hosts made, to look for after they are dropped.
    pub fn trace(&self) -> Trace {
        Trace {
            namespaces: self.namespaces.to_vec(),
            interfaces: self.interfaces.to_vec(),
            dir: self.runtime_dirs[0].parent().map(PathBuf::from).unwrap_or_default(),
        }
    }
}

/// The names of what a [`TwoHosts`] made.
pub struct Trace {
    namespaces: Vec<String>,
    interfaces: Vec<String>,
    dir: PathBuf,
}

impl Trace {
    /// What is still there: namespaces, interfaces (in this namespace), the runtime
    /// directories.
    pub fn remaining(&self) -> Vec<String> {
        let listed =
            Command::new("ip").args(["netns", "list"]).output().map(|o| o.stdout).unwrap_or_default();
        let listed = String::from_utf8_lossy(&listed);
        let namespaces = self.namespaces.iter().filter(|ns| listed.contains(ns.as_str())).cloned();
        let interfaces = self.interfaces.iter().filter(|interface| {
            Command::new("ip").args(["link", "show", interface]).output().is_ok_and(|o| o.status.success())
        });
        let dir = self.dir.exists().then(|| self.dir.display().to_string());
        namespaces.chain(interfaces.cloned()).chain(dir).collect()
    }
}

impl Drop for TwoHosts {
    /// Kills what still runs in the namespaces and deletes them (their veth ends go with
    /// them); the runtime directories go with `runtime_dirs`.
    fn drop(&mut self) {
        for ns in &self.namespaces {
            let pids =
                Command::new("ip").args(["netns", "pids", ns]).output().map(|o| o.stdout).unwrap_or_default();
            for pid in String::from_utf8_lossy(&pids).split_whitespace() {
                drop(Command::new("kill").args(["-9", pid]).status());
            }
            drop(ip(&["netns", "del", ns]));
        }
        // A veth whose namespaces were never made is still in the root namespace.
        drop(Command::new("ip").args(["link", "del", &self.interfaces[0]]).output());
        if let Some(base) = self.runtime_dirs[0].parent() {
            drop(std::fs::remove_dir_all(base));
        }
    }
}
