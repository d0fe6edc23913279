//! The envs as a Python package: the abi3 wheel builds with maturin, installs, and its
//! tests (`python/tests`, pytest) pass: Gymnasium's env checker for every id, every
//! scenario, bit for bit with Gymnasium's `MountainCar-v0` on seeded trajectories, a seed
//! fixes a trajectory, `info` and the metrics, and the vector env against single envs.

use std::path::Path;
use std::process::Command;

use integration_tests::python_with;

fn run(command: &mut Command) {
    let output = command.output().unwrap();
    assert!(
        output.status.success(),
        "{command:?}:\n{}\n{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn the_python_package_builds_and_its_tests_pass() {
    let Some(python) = python_with(&["gymnasium", "maturin", "pytest"]) else { return };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let exe = std::env::current_exe().unwrap();
    let target = exe.ancestors().nth(3).unwrap();
    let wheels = tempfile::tempdir().unwrap();
    // A target directory of its own: this test runs while cargo holds the workspace's.
    run(Command::new(python.with_file_name("maturin"))
        .args(["build", "--release", "--quiet", "--manifest-path"])
        .arg(root.join("python/Cargo.toml"))
        .arg("--out")
        .arg(wheels.path())
        .env("CARGO_TARGET_DIR", target.join("python-build")));
    let wheel = std::fs::read_dir(wheels.path()).unwrap().next().unwrap().unwrap().path();
    run(Command::new(&python)
        .args(["-m", "pip", "install", "--quiet", "--force-reinstall", "--no-deps"])
        .arg(&wheel));
    // From elsewhere, so the installed package is what is imported, not the source tree.
    let elsewhere = tempfile::tempdir().unwrap();
    run(Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider", "-W", "ignore::UserWarning"])
        .arg(root.join("python/tests"))
        .current_dir(elsewhere.path()));
}
