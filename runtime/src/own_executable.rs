//! The executable a launcher starts its child processes from.

use std::os::unix::fs::MetadataExt;
use std::path::PathBuf;

use anyhow::Context;

/// This process's own binary, to start a child from now: the path it was started from
/// while that path still holds the running binary, else `/proc/self/exe`, the running
/// binary itself, so that every child of a run or an experiment runs its parent's code
/// even after a `cargo build` replaced the file (an experiment then failed to start its
/// tests from the deleted path, and a restarted actor would have run the new build beside
/// the old learner). Asked at each start, since the file can change at any time; the
/// usual path keeps the children's process name (`launcher`, where `/proc/self/exe`
/// would name them `exe`). A file replaced between this check and the child's start
/// still starts the new file: the price of that name (copy the binary aside for long
/// experiments beside rebuilds, as docs/results/README.md's timed reproduction does).
///
/// # Errors
/// Where the path this process was started from is unknown.
pub fn own_executable() -> anyhow::Result<PathBuf> {
    let path = std::env::current_exe().context("finding this process's own executable")?;
    let identity = |meta: std::fs::Metadata| (meta.dev(), meta.ino());
    match (std::fs::metadata("/proc/self/exe").map(identity), std::fs::metadata(&path).map(identity)) {
        (Ok(running), Ok(at_path)) if running == at_path => Ok(path),
        (Ok(_), _) => Ok(PathBuf::from("/proc/self/exe")),
        (Err(_), _) => Ok(path),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// While the test binary is where it was started from, children start from that path.
    #[test]
    fn an_unchanged_binary_is_started_from_its_path() {
        assert_eq!(own_executable().unwrap(), std::env::current_exe().unwrap());
    }
}
