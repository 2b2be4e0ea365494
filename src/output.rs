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
    if !dir.is_dir() {
        return Err(io::Error::new(io::ErrorKind::NotFound, format!("there is no directory {}", dir.display())));
    }
    let mut builder = tempfile::Builder::new();
    builder.prefix(".probecut-").suffix(".tmp");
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

impl Staged {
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

/// The temporary files being written right now, so that an interrupt (Ctrl-C),
/// which skips destructors, can still remove them: see [`remove_temporary_files`].
mod in_flight {
    use std::path::{Path, PathBuf};
    use std::sync::Mutex;

    static PATHS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

    pub(super) fn register(p: &Path) {
        PATHS.lock().unwrap_or_else(|e| e.into_inner()).push(p.to_path_buf());
    }

    pub(super) fn unregister(p: &Path) {
        PATHS.lock().unwrap_or_else(|e| e.into_inner()).retain(|q| q != p);
    }

    pub(super) fn remove_all() {
        for p in PATHS.lock().unwrap_or_else(|e| e.into_inner()).drain(..) {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Delete every temporary file still being written (for an interrupt handler,
/// just before the process exits).
pub fn remove_temporary_files() {
    in_flight::remove_all();
}

/// Stage an 8-bit RGB image (`width x height`, rows top first) as a PNG for `path`:
/// the one PNG writer of the overlays, the check pictures and the report's plots.
pub fn stage_png(path: &Path, width: u32, height: u32, rgb8: &[u8]) -> io::Result<Staged> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    stage(path, |out| {
        PngEncoder::new_with_quality(out, CompressionType::Default, FilterType::Adaptive)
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
