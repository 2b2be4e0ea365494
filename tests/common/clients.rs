//! The client environments `.ci/clients` installs (`PROBECUT_CLIENTS_DIR`) and
//! running a Python script in one of them, for the client tests
//! (tests/clients.rs) and the Mitsuba benchmark (benches/vs_mitsuba.rs), which
//! include this file by path. Missing clients are a panic that says how to get
//! them: what needs them fails, it never skips.
#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};

/// The clients' directory, or a panic that says how to get it.
pub fn clients_dir() -> PathBuf {
    std::env::var_os("PROBECUT_CLIENTS_DIR").map(PathBuf::from).unwrap_or_else(|| {
        panic!("PROBECUT_CLIENTS_DIR is not set: run this under `.ci/clients` (e.g. `.ci/clients cargo test --release --test clients`)")
    })
}

/// The Python of client environment `name`.
pub fn python(name: &str) -> PathBuf {
    let python = clients_dir().join(name).join("bin/python");
    assert!(python.exists(), "{} is missing: run .ci/clients to install the clients", python.display());
    python
}

/// Run `script` with `program` (`env` added to its environment) and return the
/// JSON it prints after `PROBECUT-JSON `; a panic with its output if it fails.
pub fn run_script(program: &Path, script: &Path, args: &[&Path], env: &[(&str, &Path)]) -> Value {
    let out = std::process::Command::new(program).arg(script).args(args).envs(env.iter().copied()).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{} failed:\n{stdout}\n{}", script.display(), String::from_utf8_lossy(&out.stderr));
    let line = stdout.lines().find_map(|l| l.strip_prefix("PROBECUT-JSON ")).expect("the script prints its result");
    serde_json::from_str(line).unwrap()
}
