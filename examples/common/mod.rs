//! What the table examples share: the folder of real probes and its probe files.

use std::path::{Path, PathBuf};

/// `$PROBECUT_SHARED_PROBES`, else `../shared/probes` beside the checkout.
pub fn probes_dir() -> PathBuf {
    std::env::var_os("PROBECUT_SHARED_PROBES")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/probes"))
}

/// The probe files of `dir` (everything but its notes), sorted by name.
pub fn probe_names(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| !n.ends_with(".md"))
        .collect();
    names.sort();
    names
}
