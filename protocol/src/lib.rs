//! The wire vocabulary that actors and learners share at run time: transition batches,
//! weight snapshots and control messages, their versioned encoding, and the service
//! names of a run.
//!
//! Not built yet: the messages arrive with single-process training (issue 3) and their
//! shared-memory transport with the distributed mode (issue 4). The crate exists now so
//! the workspace has its final shape and nothing has to move later.
