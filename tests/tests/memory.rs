//! Memory stays flat over a long run: once the replay memory is full and the first
//! validation has run, the learner's and the actors' resident sets grow by no more than a
//! bound per 100,000 env steps, also across actor restarts. The short run is in CI; the
//! long one (2,000,000 env steps, an actor killed every 30 s) is `#[ignore]`d for its
//! length and writes the samples the record in docs/perf/README.md comes from.

use std::path::Path;
use std::time::{Duration, Instant};

use integration_tests::{Running, kill, number_after};

/// Growth allowed per 100,000 env steps after warm-up, per process.
const BOUND_KIB_PER_100K_STEPS: f64 = 4096.0;

/// The resident set of `pid` in KiB, if it lives.
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|line| line.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The env steps of the newest row of `validation.csv`, and how many rows it has.
fn newest_validation(run: &Path) -> (u64, usize) {
    let text = std::fs::read_to_string(run.join("validation.csv")).unwrap_or_default();
    let rows: Vec<&str> = text.lines().skip(1).filter(|line| !line.is_empty()).collect();
    let steps = rows.last().and_then(|row| row.split(',').nth(1)?.parse().ok()).unwrap_or(0);
    (steps, rows.len())
}

/// One sample: env steps (at a validation), learner and actors' resident sets (KiB).
#[derive(Clone, Debug)]
struct Sample {
    env_steps: u64,
    seconds: f64,
    learner_kib: u64,
    actors_kib: Vec<u64>,
    restarts: u32,
}

/// The current pid of each actor slot, from the launcher's "actor N started (pid P)" and
/// "actor N ended …; restarted it as incarnation K (pid P)" lines.
fn actor_pids(lines: &[String], actors: usize) -> Vec<Option<u32>> {
    let mut pids = vec![None; actors];
    for line in lines {
        let Some(slot) = number_after(line, "actor ") else { continue };
        if (line.contains(" started (pid ") || line.contains("restarted it as incarnation"))
            && let Some(pid) = number_after(line, "(pid ")
            && let Some(entry) = pids.get_mut(slot as usize)
        {
            *entry = Some(pid);
        }
    }
    pids
}

/// Runs the launcher with `args` (two actors) into `run`, sampling at each validation;
/// kills an actor (slots in turn) every `restart_every`.
fn sample_run(args: &[&str], run: &Path, restart_every: Option<Duration>) -> Vec<Sample> {
    let mut launcher = Running::start(args);
    let learner = launcher.started_pid(Duration::from_secs(60), "learner started");
    let started = Instant::now();
    let (mut samples, mut seen, mut restarts, mut last_kill) = (Vec::new(), 0, 0u32, Instant::now());
    while rss_kib(learner).is_some() {
        let (env_steps, rows) = newest_validation(run);
        if rows > seen {
            seen = rows;
            let actors = actor_pids(&launcher.lines(), 2);
            let actors_kib = actors.iter().map(|pid| pid.and_then(rss_kib).unwrap_or(0)).collect();
            if let Some(learner_kib) = rss_kib(learner) {
                let seconds = started.elapsed().as_secs_f64();
                samples.push(Sample { env_steps, seconds, learner_kib, actors_kib, restarts });
            }
        }
        if let Some(every) = restart_every
            && last_kill.elapsed() >= every
            && let Some(pid) = actor_pids(&launcher.lines(), 2)[restarts as usize % 2]
        {
            kill(pid);
            restarts += 1;
            last_kill = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let (status, log) = launcher.finish(Duration::from_secs(60));
    assert!(status.success(), "{log}");
    samples
}

/// Growth in KiB per 100,000 env steps of each process from the first sample at or
/// after `warm_steps` to the last, and (learner, actors) as a check of the bound.
fn growth_per_100k(samples: &[Sample], warm_steps: u64) -> Vec<f64> {
    let warm: Vec<&Sample> = samples.iter().filter(|s| s.env_steps >= warm_steps).collect();
    assert!(warm.len() >= 3, "too few samples after warm-up: {samples:?}");
    let (first, last) = (warm[0], warm[warm.len() - 1]);
    let per = |before: u64, after: u64| {
        (after as f64 - before as f64) / (last.env_steps - first.env_steps) as f64 * 100_000.0
    };
    let mut growth = vec![per(first.learner_kib, last.learner_kib)];
    // An actor's growth is measured within one incarnation: from the warm sample of
    // the last restart count on.
    let same_incarnations: Vec<&&Sample> = warm.iter().filter(|s| s.restarts == last.restarts).collect();
    let since = same_incarnations[0];
    if since.env_steps < last.env_steps {
        for (before, after) in since.actors_kib.iter().zip(&last.actors_kib) {
            let steps = (last.env_steps - since.env_steps) as f64;
            growth.push((*after as f64 - *before as f64) / steps * 100_000.0);
        }
    }
    growth
}

fn write_csv(samples: &[Sample], path: &Path) {
    let mut text = String::from("env_steps,seconds,learner_kib,actor0_kib,actor1_kib,actor_restarts\n");
    for s in samples {
        text.push_str(&format!(
            "{},{:.1},{},{},{},{}\n",
            s.env_steps, s.seconds, s.learner_kib, s.actors_kib[0], s.actors_kib[1], s.restarts
        ));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn resident_memory_stays_flat_after_warm_up() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let args = "--actors 2 --env mountaincar-v1 --episodes 2000 --hidden 64 --batch-size 64 --memory-size 10000 \
        --validation-interval 25 --validation-episodes 2 --quiet --run-dir";
    let args: Vec<&str> = args.split_whitespace().chain([run.to_str().unwrap()]).collect();
    let samples = sample_run(&args, &run, None);
    let growth = growth_per_100k(&samples, 30_000);
    eprintln!("growth per 100k env steps (KiB: learner, actors): {growth:?}\n{samples:?}");
    for (k, g) in growth.iter().enumerate() {
        assert!(*g <= BOUND_KIB_PER_100K_STEPS, "process {k} grew {g:.0} KiB per 100k steps: {samples:?}");
    }
}

/// The record's run: MCV1's final preset at replay ratio 0.25 for 2,000,000 env steps
/// and more (the replay memory of 100,000 full after the first 5%), an actor killed every
/// 30 s; the samples go to `$RSS_CSV` (default `rss.csv`).
#[test]
#[ignore = "long: about 10 minutes on 2 cores; run with --ignored, writes the samples of docs/perf"]
fn resident_memory_over_two_million_steps_and_actor_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let args = "--actors 2 --env mountaincar-v1 --episodes 16000 --replay-ratio 0.25 --validation-interval 250 \
        --validation-episodes 5 --quiet --run-dir";
    let args: Vec<&str> = args.split_whitespace().chain([run.to_str().unwrap()]).collect();
    let samples = sample_run(&args, &run, Some(Duration::from_secs(30)));
    let csv = std::env::var("RSS_CSV").unwrap_or_else(|_| "rss.csv".to_owned());
    write_csv(&samples, Path::new(&csv));
    assert!(samples.last().unwrap().env_steps >= 2_000_000, "{samples:?}");
    let growth = growth_per_100k(&samples, 200_000);
    eprintln!("growth per 100k env steps (KiB: learner, actors): {growth:?}");
    for (k, g) in growth.iter().enumerate() {
        assert!(*g <= BOUND_KIB_PER_100K_STEPS, "process {k} grew {g:.0} KiB per 100k steps");
    }
}
