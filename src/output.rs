//! Output staging, the bottom of every write probecut makes: an output is written
//! in full to a temporary file beside its target and renamed into place only when
//! complete ([`stage`], [`Staged::commit`]), so that no reader ever sees a
//! half-written file; staging every output of a command first and committing them
//! last writes all or nothing. An interrupt handler removes the temporary files
//! still being written ([`remove_temporary_files`]).

use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Write to `path` through a temporary file in the same directory, renamed into
/// place only once complete; `-` writes to standard output. See [`stage`].
pub fn write_atomic(path: &Path, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    stage(path, fill)?.commit()
}

/// An output written in full but not yet in place: [`Staged::commit`] puts it
/// there (a rename), dropping it leaves no trace. Staging every output of a command
/// first and committing them last means a failure part way writes nothing at all.
pub struct Staged {
    target: PathBuf,
    kind: StagedKind,
}

enum StagedKind {
    /// A temporary file beside the target, renamed over it on commit.
    File(TempGuard),
    /// Bytes for standard output, or for a target that exists and is not a regular
    /// file (`/dev/null`, a named pipe): renaming over it would replace the device.
    Bytes(Vec<u8>),
}

/// Write everything `fill` writes for `path` into a [`Staged`] output.
pub fn stage(path: &Path, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<Staged> {
    // Write through a symbolic link to its target, keeping the link.
    let target = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        _ => path.to_path_buf(),
    };
    let special = target.as_os_str() == "-" || std::fs::metadata(&target).is_ok_and(|m| !m.is_file());
    if std::fs::metadata(&target).is_ok_and(|m| m.is_dir()) {
        return Err(io::Error::other("it is a directory"));
    }
    if special {
        let mut bytes = Vec::new();
        fill(&mut bytes)?;
        return Ok(Staged { target, kind: StagedKind::Bytes(bytes) });
    }
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(io::Error::other(format!("{} is a file, not a directory", dir.display()))),
        Err(_) => {
            return Err(io::Error::new(io::ErrorKind::NotFound, format!("there is no directory {}", dir.display())));
        }
    }
    stale::remove_in(dir);
    let mut builder = tempfile::Builder::new();
    // The process id in the name tells a later run whose temporary file it is (see `stale`).
    let prefix = format!("{}{}-", stale::PREFIX, std::process::id());
    builder.prefix(&prefix).suffix(stale::SUFFIX);
    // A temporary file is private (0600); the output should be readable like any file.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
    // tempfile's own error names the random temporary path; the user asked for `path`.
    let mut tmp = builder.tempfile_in(dir).map_err(|e| io::Error::new(e.kind(), e.kind().to_string()))?;
    in_flight::register(tmp.path());
    let written = (|| {
        let mut buffered = io::BufWriter::new(tmp.as_file_mut());
        fill(&mut buffered)?;
        buffered.flush()
    })();
    if let Err(e) = written {
        in_flight::unregister(tmp.path());
        return Err(e);
    }
    Ok(Staged { target, kind: StagedKind::File(TempGuard(Some(tmp))) })
}

/// A temporary file that leaves the interrupt registry when it goes (the file
/// itself is removed by `tempfile` unless it was persisted).
struct TempGuard(Option<tempfile::NamedTempFile>);

impl Drop for TempGuard {
    fn drop(&mut self) {
        if let Some(tmp) = &self.0 {
            in_flight::unregister(tmp.path());
        }
    }
}

/// Put every staged output in place, all or none as far as the system allows:
/// standard output and devices first (the writes that can fail), then the renames,
/// which an interrupt waits for (a signal never leaves half a set). If a write
/// fails, the files not yet renamed are dropped and nothing of them is left.
pub fn commit_all(staged: Vec<Staged>) -> Result<(), (PathBuf, io::Error)> {
    let _no_interrupt = in_flight::COMMITTING.lock().unwrap_or_else(|e| e.into_inner());
    let (streams, files): (Vec<Staged>, Vec<Staged>) =
        staged.into_iter().partition(|s| matches!(s.kind, StagedKind::Bytes(_)));
    for s in streams.into_iter().chain(files) {
        let target = s.target.clone();
        s.commit().map_err(|e| (target, e))?;
    }
    Ok(())
}

impl Staged {
    /// Where this output goes.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Put the output in place.
    pub fn commit(self) -> io::Result<()> {
        match self.kind {
            StagedKind::File(mut guard) => {
                let tmp = guard.0.take().expect("a staged file is committed once");
                let temp_path = tmp.path().to_path_buf();
                let result = tmp.persist(&self.target).map(drop).map_err(|e| e.error);
                in_flight::unregister(&temp_path);
                result
            }
            StagedKind::Bytes(bytes) if self.target.as_os_str() == "-" => {
                stdout_is_open()?;
                let mut out = io::stdout().lock();
                out.write_all(&bytes)?;
                out.flush()
            }
            StagedKind::Bytes(bytes) => {
                let mut out = std::fs::OpenOptions::new().write(true).open(&self.target)?;
                out.write_all(&bytes)?;
                out.flush()
            }
        }
    }
}

/// Whether standard output was closed when the process started.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Note whether standard output is open: call first thing in `main`, before any file
/// is opened (a file opened later may be given descriptor 1 and look like stdout).
/// Rust's standard output quietly discards writes to a closed descriptor
/// (`probecut ... --json - >&-`), which would lose the output with exit 0.
pub fn note_stdout_state() {
    #[cfg(target_os = "linux")]
    {
        // Rust's runtime reopens a closed descriptor 0-2 on /dev/null, read-write,
        // before `main`; a shell's `>/dev/null` opens it write-only. So a read-write
        // /dev/null on descriptor 1 is a stdout that was closed.
        use std::os::unix::fs::MetadataExt;
        let null = std::fs::metadata("/dev/null").map(|m| m.rdev()).ok();
        // SAFETY: fstat and F_GETFL only read the descriptor's state into our buffer.
        let (stat, flags) = unsafe {
            let mut st: libc::stat = std::mem::zeroed();
            let ok = libc::fstat(1, &mut st) == 0;
            (ok.then_some(st), libc::fcntl(1, libc::F_GETFL))
        };
        let closed = match stat {
            None => true,
            Some(st) => Some(st.st_rdev) == null && flags != -1 && flags & libc::O_ACCMODE == libc::O_RDWR,
        };
        STDOUT_CLOSED.store(closed, std::sync::atomic::Ordering::Relaxed);
    }
}

fn stdout_is_open() -> io::Result<()> {
    if STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(io::Error::other("standard output is closed"));
    }
    Ok(())
}

/// The temporary files being written right now, so that an interrupt (Ctrl-C),
/// which skips destructors, can still remove them: see [`remove_temporary_files`].
mod in_flight {
    use std::path::{Path, PathBuf};
    use std::sync::Mutex;

    static PATHS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    /// Held while a set of outputs is being put in place, and by the interrupt
    /// handler before it removes anything: a signal waits for the renames to end.
    pub(super) static COMMITTING: Mutex<()> = Mutex::new(());

    pub(super) fn register(p: &Path) {
        PATHS.lock().unwrap_or_else(|e| e.into_inner()).push(p.to_path_buf());
    }

    pub(super) fn unregister(p: &Path) {
        PATHS.lock().unwrap_or_else(|e| e.into_inner()).retain(|q| q != p);
    }

    pub(super) fn remove_all() {
        let _commits_done = COMMITTING.lock().unwrap_or_else(|e| e.into_inner());
        for p in PATHS.lock().unwrap_or_else(|e| e.into_inner()).drain(..) {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Temporary files left behind by a process that was killed outright (SIGKILL,
/// a power cut): named `.probecut-<pid>-<random>.tmp`, they are removed by the next
/// run that writes into the same directory, once their process is gone.
mod stale {
    use std::collections::HashSet;
    use std::path::{Path, PathBuf};
    use std::sync::Mutex;

    pub(super) const PREFIX: &str = ".probecut-";
    pub(super) const SUFFIX: &str = ".tmp";

    /// Directories already swept by this process.
    static SWEPT: Mutex<Option<HashSet<PathBuf>>> = Mutex::new(None);

    /// Remove the stale temporary files of `dir`, once per process and directory.
    pub(super) fn remove_in(dir: &Path) {
        let key = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        if !SWEPT.lock().unwrap_or_else(|e| e.into_inner()).get_or_insert_with(HashSet::new).insert(key) {
            return;
        }
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for entry in entries.flatten() {
            let name = entry.file_name();
            if let Some(pid) = owner(&name.to_string_lossy())
                && !alive(pid)
            {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }

    /// The process id in a temporary file's name, if it is one of ours.
    pub(super) fn owner(name: &str) -> Option<u32> {
        let rest = name.strip_prefix(PREFIX)?.strip_suffix(SUFFIX)?;
        rest.split_once('-')?.0.parse().ok()
    }

    /// Whether process `pid` still runs (then its files are its own business).
    fn alive(pid: u32) -> bool {
        if pid == std::process::id() {
            return true;
        }
        #[cfg(target_os = "linux")]
        return Path::new(&format!("/proc/{pid}")).exists();
        // Elsewhere, leave every file alone rather than guess.
        #[cfg(not(target_os = "linux"))]
        return true;
    }
}

/// Delete every temporary file still being written (for an interrupt handler,
/// just before the process exits).
pub fn remove_temporary_files() {
    in_flight::remove_all();
}

/// Stage an 8-bit RGB image (`width x height`, rows top first) as a PNG for `path`:
/// the one PNG writer of the overlays, the check pictures and the report's plots.
/// Fast compression: studio's 3000x1500 overlay takes 15 ms and 900 KB where the
/// default level took 128 ms and 501 KB, and the check's picture 0.5 against 3.3 ms
/// (docs/performance.md); these are pictures to look at, written on every run.
pub fn stage_png(path: &Path, width: u32, height: u32, rgb8: &[u8]) -> io::Result<Staged> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    stage(path, |out| {
        PngEncoder::new_with_quality(out, CompressionType::Fast, FilterType::Adaptive)
            .write_image(rgb8, width, height, image::ExtendedColorType::Rgb8)
            .map_err(io::Error::other)
    })
}

/// A file format for values of type `T`: the one trait behind the light formats
/// (`emit::Emitter`, above this layer) and the report's tables (`report::export`).
pub trait Format<T: ?Sized>: Sync {
    /// The format's name, as the command line and messages give it.
    fn name(&self) -> &'static str;
    /// File name extension of its files (without the dot).
    fn extension(&self) -> &'static str;
    /// Write `value` in this format.
    fn write(&self, value: &T, out: &mut dyn Write) -> io::Result<()>;
}

/// Stage `value` written in `format` for `path` (see [`stage`]).
pub fn stage_as<T: ?Sized>(format: &dyn Format<T>, value: &T, path: &Path) -> io::Result<Staged> {
    stage(path, |out| format.write(value, out))
}

/// `value` written in `format`, as a string (tests, the terminal).
pub fn to_string<T: ?Sized>(format: &dyn Format<T>, value: &T) -> String {
    let mut buf = Vec::new();
    format.write(value, &mut buf).expect("writing to memory does not fail");
    String::from_utf8_lossy(&buf).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stale_temporary_file_of_a_dead_process_is_removed() {
        let dir = tempfile::tempdir().unwrap();
        // Process ids above the kernel's pid_max (4194304) never run.
        let stale = dir.path().join(".probecut-4194999-abc.tmp");
        let foreign = dir.path().join(".probecut-notours.tmp");
        let own = dir.path().join(format!(".probecut-{}-xyz.tmp", std::process::id()));
        for p in [&stale, &foreign, &own] {
            std::fs::write(p, b"x").unwrap();
        }
        write_atomic(&dir.path().join("out.txt"), |w| w.write_all(b"ok")).unwrap();
        assert!(!stale.exists(), "the dead process's file is removed");
        assert!(foreign.exists() && own.exists(), "files not provably stale are kept");
        assert_eq!(std::fs::read(dir.path().join("out.txt")).unwrap(), b"ok");
        assert_eq!(stale::owner(".probecut-12-r4nd.tmp"), Some(12));
        assert_eq!(stale::owner("probecut-12-r.tmp"), None);
    }

    #[test]
    fn a_file_where_a_directory_should_be_is_named_as_such() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("plain");
        std::fs::write(&file, b"x").unwrap();
        let err = write_atomic(&file.join("out.txt"), |w| w.write_all(b"ok")).unwrap_err();
        assert!(err.to_string().contains("is a file, not a directory"), "{err}");
    }
}
