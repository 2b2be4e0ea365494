//! Signals at seeded moments (issue 10, item 2): SIGINT, SIGTERM and SIGHUP during
//! `convert` (with the check and an overlay, the reference rendered afresh) and
//! `report` leave no temporary file and no partial output set, and end with status
//! 128 + the signal (or the run had finished, with its whole set). After SIGKILL in
//! the middle of a write, the next run into that directory removes the stale
//! temporaries, whose names carry the dead process's id.

#![cfg(target_os = "linux")]

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const SEED: u64 = 0x5167_2026;
const SIGNALS: [(libc::c_int, &str); 3] =
    [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM"), (libc::SIGHUP, "SIGHUP")];

/// The `i`-th delay of a seeded sequence, uniform in `[from, to)` (splitmix64's finaliser
/// on `SEED + i`).
fn delay(i: u64, from: Duration, to: Duration) -> Duration {
    let mut z = SEED.wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    let unit = (z ^ (z >> 31)) as f64 / u64::MAX as f64;
    from + (to - from).mul_f64(unit)
}

fn names(dir: &Path) -> BTreeSet<String> {
    match std::fs::read_dir(dir) {
        Ok(entries) => entries.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect(),
        Err(_) => BTreeSet::new(),
    }
}

fn temporaries(dir: &Path) -> Vec<String> {
    names(dir).into_iter().filter(|n| n.starts_with(".probecut-") && n.ends_with(".tmp")).collect()
}

fn send(child: &Child, signal: libc::c_int) {
    // SAFETY: kill(2) with the id of a child this test spawned and has not reaped.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, signal) }, 0);
}

/// A command of the binary with its own reference cache and working directory.
fn probecut(work: &Path, args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_probecut"));
    cmd.args(args)
        .current_dir(work)
        .env("PROBECUT_CACHE_DIR", work.join("cache"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    cmd
}

/// Run `args` in a fresh directory, sending `signal` after `after`; then check the status
/// and that `out` (relative to the directory) holds no temporary and either nothing of
/// `set` or all of it. Returns whether the signal came before the end.
fn interrupted(args: &[&str], out: &str, set: &BTreeSet<String>, signal: (libc::c_int, &str), after: Duration) -> bool {
    use std::os::unix::process::ExitStatusExt;
    let work = tempfile::tempdir().unwrap();
    let mut child = probecut(work.path(), args).spawn().unwrap();
    std::thread::sleep(after);
    let finished_before = child.try_wait().unwrap().is_some();
    if !finished_before {
        send(&child, signal.0);
    }
    let output = child.wait_with_output().unwrap();
    let what = format!("{} after {after:?}: {:?} {}", signal.1, output.status, String::from_utf8_lossy(&output.stderr));
    assert_eq!(output.status.signal(), None, "{what}");
    let code = output.status.code().unwrap();
    let out_dir = work.path().join(out);
    for dir in [out_dir.as_path(), work.path(), &work.path().join("cache")] {
        assert!(temporaries(dir).is_empty(), "{what}: left {:?} in {}", temporaries(dir), dir.display());
    }
    let written = names(&out_dir);
    if code == 0 {
        assert_eq!(&written, set, "{what}: finished but not with its whole set");
        false
    } else {
        assert!(!finished_before, "{what}");
        assert_eq!(code, 128 + signal.0, "{what}");
        assert!(written.is_empty() || &written == set, "{what}: a partial set {written:?}");
        true
    }
}

/// The files a whole uninterrupted run writes into `out`, and how long it takes.
fn whole_run(args: &[&str], out: &str) -> (BTreeSet<String>, Duration) {
    let work = tempfile::tempdir().unwrap();
    let start = Instant::now();
    let output = probecut(work.path(), args).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    (names(&work.path().join(out)), start.elapsed())
}

/// Signals at seeded moments over the whole of a run (and a little past it), one thread
/// per core; returns how many came before the end.
fn signal_trials(args: &[&str], out: &str, trials: u64, first: u64) -> usize {
    let (set, took) = whole_run(args, out);
    assert!(set.len() >= 2, "{set:?}");
    let hits = std::sync::atomic::AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for lane in 0..2 {
            let (set, hits) = (&set, &hits);
            scope.spawn(move || {
                for t in (lane..trials).step_by(2) {
                    // From 50 ms (the handler is installed at once; a signal before main is the
                    // shell's business) to 20% past the uninterrupted run's length.
                    let after = delay(first + t, Duration::from_millis(50), took.mul_f64(1.2));
                    let signal = SIGNALS[t as usize % SIGNALS.len()];
                    if interrupted(args, out, set, signal, after) {
                        hits.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                }
            });
        }
    });
    hits.into_inner()
}

fn quarry() -> PathBuf {
    common::shipped("quarry_01_latlong.hdr")
}

#[test]
fn convert_with_the_check_and_an_overlay_stops_cleanly_on_every_signal() {
    let probe = quarry();
    let args = [
        "convert",
        probe.to_str().unwrap(),
        "-n",
        "16",
        "--check-spp",
        "32",
        "--overlay",
        "out/overlay.png",
        "--out-dir",
        "out",
    ];
    let hits = signal_trials(&args, "out", 9, 0);
    assert!(hits >= 3, "only {hits} of 9 signals came before the end: the delays do not cover the run");
}

#[test]
fn report_stops_cleanly_on_every_signal() {
    let probe = quarry();
    let args =
        ["report", probe.to_str().unwrap(), "--counts", "1,2,4", "--spp", "1,2", "--width", "32", "--out-dir", "out"];
    let hits = signal_trials(&args, "out", 6, 100);
    assert!(hits >= 2, "only {hits} of 6 signals came before the end");
}

/// A 2048 x 1024 lat-long PFM of seeded noise: 200000 lights of it make a JSON of tens of
/// megabytes, long enough to be killed while it is written.
fn noisy_pfm(path: &Path) {
    let (w, h) = (2048usize, 1024usize);
    let mut bytes = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
    let mut z = SEED;
    for _ in 0..w * h * 3 {
        z ^= z << 13;
        z ^= z >> 7;
        z ^= z << 17;
        bytes.extend_from_slice(&((z >> 40) as f32 / (1u64 << 24) as f32 + 0.01).to_le_bytes());
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn sigkill_mid_write_leaves_temporaries_that_the_next_run_removes() {
    let work = tempfile::tempdir().unwrap();
    let big = work.path().join("noise.pfm");
    noisy_pfm(&big);
    let out = work.path().join("out");
    let mut child =
        probecut(work.path(), &["convert", big.to_str().unwrap(), "-n", "200000", "--no-check", "--out-dir", "out"])
            .spawn()
            .unwrap();
    let pid = child.id();
    let start = Instant::now();
    let stale = loop {
        let ours: Vec<String> =
            temporaries(&out).into_iter().filter(|n| n.starts_with(&format!(".probecut-{pid}-"))).collect();
        if !ours.is_empty() {
            break ours;
        }
        assert!(child.try_wait().unwrap().is_none(), "finished before a temporary was seen");
        assert!(start.elapsed() < Duration::from_secs(120), "no temporary after two minutes");
        std::thread::sleep(Duration::from_millis(1));
    };
    send(&child, libc::SIGKILL);
    child.wait().unwrap();
    let left = temporaries(&out);
    assert!(!left.is_empty(), "SIGKILL skips every clean-up, so {stale:?} should still be there");
    assert!(
        !names(&out).iter().any(|n| n.ends_with(".json")),
        "a JSON was committed before the kill: {:?}",
        names(&out)
    );

    // A small conversion into the same directory sweeps the dead process's files.
    let small = quarry();
    let next =
        probecut(work.path(), &["convert", small.to_str().unwrap(), "-n", "4", "--no-check", "--out-dir", "out"])
            .output()
            .unwrap();
    assert!(next.status.success(), "{}", String::from_utf8_lossy(&next.stderr));
    assert!(temporaries(&out).is_empty(), "the stale {:?} survived the next run", temporaries(&out));
    let expected: BTreeSet<String> = ["quarry_01_latlong-4.json", "quarry_01_latlong-4.pbrt"].map(String::from).into();
    assert_eq!(names(&out), expected);
}
