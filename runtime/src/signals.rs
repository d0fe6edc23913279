//! SIGINT and SIGTERM: the one place a process asks whether it was told to stop. A
//! process that waits on a shared-memory link hears them through the link
//! (`transport::Link::termination_requested`); one that waits on nothing, such as the
//! single-process driver or the experiment runner, asks here. Both read the handler
//! iceoryx2 installs, so a signal is seen by whichever asks first.

/// Whether SIGINT or SIGTERM arrived since the last call (the handler is installed by
/// the first call, so call it once before the work starts).
pub fn termination_requested() -> bool {
    iceoryx2_bb_posix::signal::SignalHandler::termination_requested()
}

/// Sends SIGINT to `child`, which then ends as on Ctrl-C (a training run saves a
/// checkpoint first).
///
/// # Errors
/// If the child is gone or may not be signalled.
pub fn interrupt(child: &std::process::Child) -> anyhow::Result<()> {
    use iceoryx2_bb_posix::process::{Process, ProcessId};
    use iceoryx2_bb_posix::signal::Signal;
    let pid = i32::try_from(child.id()).map_err(|_| anyhow::anyhow!("pid {} is out of range", child.id()))?;
    Process::from_pid(ProcessId::new(pid))
        .send_signal(Signal::Interrupt)
        .map_err(|e| anyhow::anyhow!("cannot interrupt process {pid}: {e:?}"))
}
