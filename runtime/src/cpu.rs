//! The CPU time a process used, for `summary.json`: whether the learner had a core to
//! itself shows as its CPU seconds over its wall seconds.

/// Seconds all threads of this process ran on a CPU so far, from the scheduler's own
/// account (`/proc/self/task/*/schedstat`, nanoseconds); `None` where there is no such
/// account (not Linux, or schedstats off). A thread that ends between the listing and
/// the read of its file is left out: its time is lost with it.
pub fn process_seconds() -> Option<f64> {
    let mut nanoseconds = 0u64;
    let mut read = false;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let Ok(stat) = std::fs::read_to_string(task.ok()?.path().join("schedstat")) else { continue };
        nanoseconds += stat.split_whitespace().next()?.parse::<u64>().ok()?;
        read = true;
    }
    read.then_some(nanoseconds as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use super::*;

    /// Spinning makes the count grow by a tenth of a second, however loaded the machine
    /// (other tests run beside it, so the spin goes on until it has had that much), and
    /// never by more than the cores could give in the time that passed.
    #[test]
    fn a_busy_thread_adds_its_time() {
        let before = process_seconds().expect("Linux keeps schedstat");
        let started = Instant::now();
        let mut x = 0u64;
        let mut used = 0.0;
        while used < 0.1 && started.elapsed() < Duration::from_secs(20) {
            for _ in 0..1_000_000 {
                x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
            }
            used = process_seconds().unwrap() - before;
        }
        let cores = std::thread::available_parallelism().map_or(1, usize::from) as f64;
        assert!(used >= 0.1, "{used} s in {:?}", started.elapsed());
        assert!(used <= started.elapsed().as_secs_f64() * cores + 0.05, "{used} s");
    }
}
