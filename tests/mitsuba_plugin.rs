//! The Python package (`python/`) and its Mitsuba 3 plugin: builds a venv under the target
//! directory (`mitsuba-venv`, kept between runs) with Mitsuba 3 from PyPI, installs
//! `./python` into it with `pip`, and runs `python/tests` with pytest against the
//! `libglints.so` and `glints` binary this `cargo test` built (docs/mitsuba-plugin.md).
//!
//! Needs `python3` with `venv` (scripts/setup.sh installs `python3-venv`, and `libllvm19`
//! for Mitsuba's `llvm_ad_rgb`) and access to PyPI on the first run.

use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// What the venv gets from PyPI (the versions the plugin was measured with).
const REQUIREMENTS: &[&str] = &[
    "mitsuba==3.9.1",
    "drjit==1.5.0",
    "numpy",
    "pytest",
    "setuptools",
    "wheel",
];

/// `<target>/release/deps`, which holds the `libglints.so` this run built.
fn deps_dir() -> PathBuf {
    std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf()
}

fn run(cmd: &mut Command, what: &str) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{what} failed:\n{text}");
    text
}

/// The venv's python, made (and filled from PyPI) on the first run.
fn venv() -> PathBuf {
    let dir = deps_dir().join("../../mitsuba-venv");
    let python = dir.join("bin/python");
    let stamp = dir.join("requirements.txt");
    let wanted = REQUIREMENTS.join("\n");
    if std::fs::read_to_string(&stamp).ok().as_deref() == Some(wanted.as_str()) {
        return python;
    }
    if !python.exists() {
        run(
            Command::new("python3").args(["-m", "venv"]).arg(&dir),
            "python3 -m venv (install python3-venv: scripts/setup.sh)",
        );
    }
    run(
        Command::new(&python)
            .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
            .args(REQUIREMENTS),
        "pip install of Mitsuba 3 and numpy from PyPI (is PyPI reachable?)",
    );
    std::fs::write(&stamp, wanted).unwrap();
    python
}

#[test]
fn python_package_and_mitsuba_plugin() {
    let python = venv();
    let lib = deps_dir().join("libglints.so");
    assert!(lib.exists(), "{} was not built", lib.display());
    let root = Path::new(ROOT);
    // What a user runs: pip install ./python (bundling this run's library).
    run(
        Command::new(&python)
            .args(["-m", "pip", "install", "-q", "--disable-pip-version-check"])
            .args(["--no-deps", "--no-build-isolation", "--force-reinstall"])
            .arg(root.join("python"))
            .env("GLINTS_LIBRARY", &lib),
        "pip install ./python",
    );
    let out = run(
        Command::new(&python)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(root.join("python/tests"))
            .current_dir(root)
            .env_remove("GLINTS_LIBRARY")
            .env("GLINTS_BIN", env!("CARGO_BIN_EXE_glints")),
        "pytest python/tests",
    );
    assert!(out.contains(" passed"), "{out}");
}
