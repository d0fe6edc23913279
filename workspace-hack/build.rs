//! Empty: a build script makes Cargo resolve this crate's build dependencies, whose
//! features are what it is for (see Cargo.toml).

fn main() {}
