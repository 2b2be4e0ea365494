//! Writing conversions out: one small module per format behind [`Emitter`]
//! (after hyperfine's `export/`), and [`write_atomic`] so that no reader ever
//! sees a half-written file.

pub mod json;
pub mod pbrt;

use crate::frame::Frame;
use crate::lights::{Conversion, Intensity};
use crate::probe::Layout;
use std::io::{self, Write};
use std::path::Path;

/// Where the lights came from.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SourceInfo {
    pub path: String,
    pub format: String,
    pub layout: Layout,
    pub width: usize,
    pub height: usize,
}

/// The image that median cut partitioned (region boxes refer to it).
#[derive(Clone, Debug, serde::Serialize)]
pub struct GridInfo {
    /// `"probe"` when the probe itself was partitioned, `"latlong-resampled"` for
    /// the lat-long splat of an angular probe.
    pub image: &'static str,
    pub width: usize,
    pub height: usize,
}

/// Everything an emitter needs to describe one conversion.
#[derive(Clone, Debug)]
pub struct Document<'a> {
    pub source: SourceInfo,
    pub grid: GridInfo,
    pub conversion: &'a Conversion,
    pub frame: Frame,
    pub intensity: Intensity,
    /// One-line remarks that belong in the file header (sanitised pixels, shortfall...).
    pub notes: Vec<String>,
}

/// An output format.
pub trait Emitter {
    /// Write `doc` to `out`.
    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()>;
}

/// Write to `path` through a temporary file in the same directory, renamed into
/// place only once complete; `-` writes to standard output. A path that exists and
/// is not a regular file (`/dev/null`, a named pipe) is written directly: renaming
/// over it would replace the device.
pub fn write_atomic(path: &Path, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    if path.as_os_str() == "-" {
        let stdout = io::stdout();
        let mut lock = stdout.lock();
        fill(&mut lock)?;
        return lock.flush();
    }
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
            return Err(io::Error::other("it is a directory"));
        }
        let mut out = io::BufWriter::new(std::fs::OpenOptions::new().write(true).open(path)?);
        fill(&mut out)?;
        return out.flush();
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".probecut-").suffix(".tmp");
    // A temporary file is private (0600); the output should be readable like any file.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
    // tempfile's own error names the random temporary path; the user asked for `path`.
    if !dir.is_dir() {
        return Err(io::Error::new(io::ErrorKind::NotFound, format!("there is no directory {}", dir.display())));
    }
    // tempfile's own error names the random temporary path; the user asked for `path`.
    let mut tmp = builder.tempfile_in(dir).map_err(|e| io::Error::new(e.kind(), e.kind().to_string()))?;
    {
        let mut buffered = io::BufWriter::new(tmp.as_file_mut());
        fill(&mut buffered)?;
        buffered.flush()?;
    }
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Write `doc` with `emitter` to `path`, atomically.
pub fn emit_to(emitter: &dyn Emitter, doc: &Document, path: &Path) -> io::Result<()> {
    write_atomic(path, |out| emitter.write(doc, out))
}

/// A number as pbrt and people both read it: plain for ordinary magnitudes,
/// exponent form for extreme ones, with f32 precision (what pbrt parses into).
pub fn format_number(v: f64) -> String {
    let f = v as f32;
    if f == 0.0 {
        "0".to_string()
    } else if (1e-4..1e7).contains(&f.abs()) {
        format!("{f}")
    } else {
        format!("{f:e}")
    }
}
