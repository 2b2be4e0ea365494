//! Writing conversions out: one small module per format behind [`Emitter`]
//! (after hyperfine's `export/`), and [`write_atomic`] so that no reader ever
//! sees a half-written file.

pub mod json;
pub mod pbrt;

use crate::frame::Frame;
use crate::lights::{Conversion, Intensity};
use crate::probe::Layout;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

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
    /// The options that shaped the lights, so that a result can be reproduced.
    pub settings: Settings,
    /// One-line remarks that belong in the file header (sanitised pixels, shortfall...).
    pub notes: Vec<String>,
}

/// The conversion options beyond the count, as written into the outputs.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Settings {
    pub method: &'static str,
    pub intensity: &'static str,
    /// `--hemisphere` normal (probe frame).
    pub hemisphere: Option<[f64; 3]>,
    /// `--cull-below` normal (probe frame).
    pub cull_below: Option<[f64; 3]>,
    pub min_energy: Option<f64>,
    pub fold: bool,
    pub pbrt_transform: Option<String>,
    /// `--horizon`, `--seam`, `--lloyd K` (`partition::Options`); left out of the JSON when off.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub horizon: bool,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub seam: bool,
    #[serde(skip_serializing_if = "is_zero")]
    pub lloyd: u32,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

impl Settings {
    /// The settings as `--flag value` words, for a comment line.
    pub fn as_flags(&self) -> String {
        let axis = |v: [f64; 3]| format!("{:.6},{:.6},{:.6}", v[0], v[1], v[2]);
        let mut flags = vec![format!("--method {}", self.method), format!("--intensity {}", self.intensity)];
        flags.extend(self.hemisphere.map(|v| format!("--hemisphere {}", axis(v))));
        flags.extend(self.cull_below.map(|v| format!("--cull-below {}", axis(v))));
        flags.extend(self.min_energy.map(|f| format!("--min-energy {f}")));
        if self.fold {
            flags.push("--fold".into());
        }
        if self.horizon {
            flags.push("--horizon".into());
        }
        if self.seam {
            flags.push("--seam".into());
        }
        if self.lloyd > 0 {
            flags.push(format!("--lloyd {}", self.lloyd));
        }
        flags.join(" ")
    }
}

/// An output format.
pub trait Emitter {
    /// Write `doc` to `out`.
    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()>;
}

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

/// Stage `doc` written by `emitter` for `path` (see [`stage`]).
pub fn stage_document(emitter: &dyn Emitter, doc: &Document, path: &Path) -> io::Result<Staged> {
    stage(path, |out| emitter.write(doc, out))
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
