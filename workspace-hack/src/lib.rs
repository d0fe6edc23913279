//! `workspace-hack`: no code. Its dependencies in `Cargo.toml` turn on, in the main build,
//! the features that the test build's crates turn on in dependencies both builds share,
//! so the second of the README's two commands reuses what the first built instead of
//! building burn and everything on serde again (docs/perf/README.md, "Building once").
