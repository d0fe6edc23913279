//! The CPU time a process used, for `summary.json`: whether the learner had a core to
//! itself shows as its CPU seconds over its wall seconds.

/// Seconds all threads of this process ran on a CPU so far, from the scheduler's own
/// account (`/proc/self/task/*/schedstat`, nanoseconds); `None` where there is no such
/// account (not Linux, or schedstats off).
pub fn process_seconds() -> Option<f64> {
    let mut nanoseconds = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        nanoseconds += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(nanoseconds as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use super::*;

    #[test]
    fn a_busy_thread_adds_its_time() {
        let before = process_seconds().expect("Linux keeps schedstat");
        let started = Instant::now();
        let mut x = 0u64;
        while started.elapsed() < Duration::from_millis(200) {
            x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
        }
        let used = process_seconds().unwrap() - before;
        // Other tests run beside it: at least most of its own 200 ms, at most what the
        // machine's cores could give in the time that passed.
        let cores = std::thread::available_parallelism().map_or(1, usize::from) as f64;
        assert!(used >= 0.1, "{used} s");
        assert!(used <= started.elapsed().as_secs_f64() * cores + 0.05, "{used} s");
    }
}
