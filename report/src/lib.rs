//! The report: reads experiment directories (what `launcher experiment` writes), draws
//! their figures and writes one Markdown and one HTML report that sets each of our
//! numbers beside the dissertation's. It reads files only, never trains or evaluates,
//! so a report can be made again, or elsewhere, from the directories alone.
//!
//! ```text
//! let experiments = report::find(dir)?.iter().map(|d| report::Experiment::read(d)).collect()?;
//! report::write(&experiments, &dir.join("report"))?;   // report.md, report.html, figures/
//! ```

pub mod causes;
pub mod dissertation;
mod experiment;
pub mod fidelity;
pub mod figures;
mod format;
mod write;

pub use experiment::{Agent, Configuration, Experiment, Row, find, read_csv};
pub use format::with_spread;
pub use write::{Written, counted, write};
