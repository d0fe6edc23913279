//! `lab`: many training runs at once, each a child process of this executable. An
//! [`experiment`] is a grid of configurations × seeds with a validation curve across
//! seeds per configuration and greedy tests of its representative agent; [`reproduce()`]
//! runs the dissertation's experiments and writes their report; [`bench`] times whole
//! training runs, single-process and distributed.
//!
//! Design decision: every run is a child process started through one job pool
//! ([`Job`], [`run_jobs`]), never a thread of this one. A run then crashes, is killed or
//! is interrupted alone; its stderr goes to its own log; and a later invocation of the
//! same command finds finished runs on disk and goes on with the rest, which is what
//! makes a six-hour reproduction resumable.

mod aggregate;
pub mod bench;
mod definition;
pub mod experiment;
mod finished;
mod pool;
mod references;

pub use bench::BenchOptions;
pub use experiment::{ExperimentOptions, report, reproduce};
pub use pool::{Failure, Job, Tally, run_jobs};
pub use references::Reference;
