//! Seeded hostile mutations of real probes (issue 10, "How it will be checked"):
//! bit flips, bytes set to 0, 255 or noise, lying header fields, truncations and
//! appended junk, each run through the real binary under a 1 GB address-space limit.
//! Every run either succeeds with finite, self-consistent outputs, or is refused
//! with exit 1 and one clean line naming the file; none aborts, hangs or leaves a
//! file behind. The inputs of failing runs are kept in the target's temporary
//! directory (`mutations/`) so that a seed can be replayed by hand.

mod common;

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The master seed: every mutation's seed derives from it, its source and its index.
const SEED: u64 = 0x1d_2026_1214;
/// A run longer than this is a hang.
const HANG: Duration = Duration::from_secs(60);
const LIGHTS: usize = 16;

/// splitmix64 (Steele, Lea & Flood 2014): small, seedable and good enough to pick bytes.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed)
    }
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn byte(&mut self) -> u8 {
        self.next() as u8
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Radiance,
    Pfm,
    Exr,
}

/// One real probe and what the mutations need to know of its layout.
struct Source {
    path: PathBuf,
    bytes: Vec<u8>,
    kind: Kind,
    /// Bytes before the pixel data (Radiance, PFM) or before the chunk table (EXR).
    header_len: usize,
    /// Offsets where a truncation cuts a structure in two.
    structure: Vec<usize>,
    runs: usize,
}

impl Source {
    fn new(path: PathBuf, runs: usize) -> Source {
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let kind = match path.extension().and_then(|e| e.to_str()) {
            Some("hdr") => Kind::Radiance,
            Some("pfm") => Kind::Pfm,
            Some("exr") => Kind::Exr,
            other => panic!("no mutations for {other:?}"),
        };
        let (header_len, structure) = match kind {
            Kind::Radiance => radiance_structure(&bytes),
            Kind::Pfm => pfm_structure(&bytes),
            Kind::Exr => exr_structure(&bytes),
        };
        Source { path, bytes, kind, header_len, structure, runs }
    }

    fn stem(&self) -> String {
        self.path.file_stem().unwrap().to_string_lossy().into_owned()
    }

    fn extension(&self) -> &'static str {
        match self.kind {
            Kind::Radiance => "hdr",
            Kind::Pfm => "pfm",
            Kind::Exr => "exr",
        }
    }
}

fn find(bytes: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    bytes.get(from..)?.windows(needle.len()).position(|w| w == needle).map(|p| p + from)
}

/// Radiance: the magic line, the blank line ending the variables, the resolution line, then
/// the scan lines (each new-style RLE line starts with 2 2 hi lo).
fn radiance_structure(b: &[u8]) -> (usize, Vec<usize>) {
    let magic_end = find(b, b"\n", 0).unwrap() + 1;
    let blank = find(b, b"\n\n", 0).expect("a Radiance header ends in a blank line") + 1;
    let header_len = find(b, b"\n", blank + 1).unwrap() + 1;
    let pixels = b.len() - header_len;
    let structure = vec![
        0,
        2,
        magic_end,
        blank,
        blank + 1,
        header_len - 1,
        header_len,
        header_len + 2,
        header_len + 4,
        header_len + pixels / 3,
        header_len + pixels / 2,
        b.len() - 1,
    ];
    (header_len, structure)
}

/// PFM: three text lines (magic, size, scale), then raw floats, bottom row first.
fn pfm_structure(b: &[u8]) -> (usize, Vec<usize>) {
    let l1 = find(b, b"\n", 0).unwrap() + 1;
    let l2 = find(b, b"\n", l1).unwrap() + 1;
    let header_len = find(b, b"\n", l2).unwrap() + 1;
    let structure = vec![
        0,
        1,
        l1 - 1,
        l1,
        l2 - 1,
        l2,
        header_len - 1,
        header_len,
        header_len + 6,
        header_len + 12,
        b.len() - 4,
        b.len() - 1,
    ];
    (header_len, structure)
}

/// An EXR attribute: its name, and where its value lies.
struct Attribute {
    name: String,
    /// Offset of the 4-byte size field; the value follows it.
    size_at: usize,
    value_at: usize,
    len: usize,
}

/// The attributes of a single-part EXR header (magic, version, then name\0 type\0 size value
/// until an empty name: OpenEXR file layout) and the offset just past the header.
fn exr_attributes(b: &[u8]) -> (Vec<Attribute>, usize) {
    let mut at = 8;
    let mut attributes = Vec::new();
    while b[at] != 0 {
        let name_end = find(b, b"\0", at).unwrap();
        let type_end = find(b, b"\0", name_end + 1).unwrap();
        let size_at = type_end + 1;
        let len = i32::from_le_bytes(b[size_at..size_at + 4].try_into().unwrap()) as usize;
        let name = String::from_utf8_lossy(&b[at..name_end]).into_owned();
        attributes.push(Attribute { name, size_at, value_at: size_at + 4, len });
        at = size_at + 4 + len;
    }
    (attributes, at + 1)
}

/// EXR: the header, the chunk offset table (its first entry is where the chunks begin),
/// then the chunks (y, size, data).
fn exr_structure(b: &[u8]) -> (usize, Vec<usize>) {
    let (_, header_len) = exr_attributes(b);
    let first_chunk = u64::from_le_bytes(b[header_len..header_len + 8].try_into().unwrap()) as usize;
    let mut structure = vec![4, 8, header_len - 1, header_len, header_len + 4, header_len + 8, first_chunk - 8];
    for entry in 0..3 {
        let at = header_len + 8 * entry;
        let chunk = u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
        structure.extend([chunk, chunk + 4, chunk + 8, chunk + 9]);
    }
    structure.extend([b.len() / 2, b.len() - 1]);
    (header_len, structure)
}

/// A mutated file and the name of its mutation (for the summary and the failure list).
struct Mutant {
    bytes: Vec<u8>,
    what: String,
}

/// A position weighted towards the header, where one byte changes the most.
fn position(rng: &mut Rng, src: &Source) -> usize {
    if rng.below(2) == 0 { rng.below((src.header_len + 64).min(src.bytes.len())) } else { rng.below(src.bytes.len()) }
}

fn mutate(src: &Source, rng: &mut Rng) -> Mutant {
    let mut b = src.bytes.clone();
    let what = match rng.below(20) {
        0..=4 => {
            let flips = 1 + rng.below(8);
            for _ in 0..flips {
                let at = position(rng, src);
                b[at] ^= 1 << rng.below(8);
            }
            format!("bit-flip x{flips}")
        }
        5..=9 => {
            let count = 1 + rng.below(4);
            let value = *rng.pick(&["0", "255", "random"]);
            for _ in 0..count {
                let at = position(rng, src);
                b[at] = match value {
                    "0" => 0,
                    "255" => 255,
                    _ => rng.byte(),
                };
            }
            format!("byte-set {value} x{count}")
        }
        10..=13 => return header_edit(src, rng),
        14..=15 => {
            let at = rng.below(b.len());
            b.truncate(at);
            "truncate random".into()
        }
        16..=17 => {
            let at = (*rng.pick(&src.structure) as isize + rng.below(3) as isize - 1).clamp(0, b.len() as isize - 1);
            b.truncate(at as usize);
            "truncate structural".into()
        }
        _ => {
            let count = 1 + rng.below(4096);
            if rng.below(4) == 0 {
                b.extend_from_slice(&src.bytes[..src.header_len.min(count)]);
                "append header copy".into()
            } else {
                b.extend((0..count).map(|_| rng.byte()));
                "append junk".into()
            }
        }
    };
    Mutant { bytes: b, what }
}

fn header_edit(src: &Source, rng: &mut Rng) -> Mutant {
    match src.kind {
        Kind::Radiance => radiance_edit(src, rng),
        Kind::Pfm => pfm_edit(src, rng),
        Kind::Exr => exr_edit(src, rng),
    }
}

/// Replace `b[range]` by `with`.
fn splice(b: &[u8], range: std::ops::Range<usize>, with: &[u8]) -> Vec<u8> {
    [&b[..range.start], with, &b[range.end..]].concat()
}

/// Sizes a header may lie with, given the true `w x h`.
fn lying_sizes(rng: &mut Rng, w: i64, h: i64) -> (String, String) {
    let (x, y) = match rng.below(12) {
        0 => (16384, 16384),
        1 => (w, h / 2),
        2 => (w, h * 2),
        3 => (w + 1, h),
        4 => (w, h - 1),
        5 => (0, h),
        6 => (w, 0),
        7 => (-w, h),
        8 => (1 << 31, 2),
        9 => (h, w),
        10 => (rng.below(1 << 20) as i64, rng.below(1 << 20) as i64),
        _ => return ("99999999999999999999".into(), h.to_string()),
    };
    (x.to_string(), y.to_string())
}

fn radiance_edit(src: &Source, rng: &mut Rng) -> Mutant {
    let b = &src.bytes;
    let blank = find(b, b"\n\n", 0).unwrap() + 1;
    let res = blank + 1..src.header_len - 1;
    let line = String::from_utf8_lossy(&b[res.clone()]).into_owned();
    let f: Vec<&str> = line.split_whitespace().collect();
    let (h, w): (i64, i64) = (f[1].parse().unwrap(), f[3].parse().unwrap());
    let (bytes, what) = match rng.below(6) {
        0 => {
            let (x, y) = lying_sizes(rng, w, h);
            let y_sign = *rng.pick(&["-Y", "+Y"]);
            let x_sign = *rng.pick(&["+X", "-X"]);
            let text = if rng.below(4) == 0 {
                format!("{} {x} {} {y}", x_sign.replace('X', "Y"), y_sign.replace('Y', "X"))
            } else {
                format!("{y_sign} {y} {x_sign} {x}")
            };
            (splice(b, res, text.as_bytes()), format!("resolution line {text:?}"))
        }
        1 => {
            let value = *rng.pick(&["1e-40", "0", "-1", "nan", "inf", "1e40", "abc", "", "2", "1e-30 3"]);
            let text = format!("EXPOSURE={value}\n");
            (splice(b, blank..blank, text.as_bytes()), format!("EXPOSURE={value}"))
        }
        2 => {
            let format = find(b, b"FORMAT=", 0).unwrap();
            let end = find(b, b"\n", format).unwrap();
            let value =
                *rng.pick(&["FORMAT=32-bit_rle_xyze", "FORMAT=", "FORMAT=32-bit_rle_rgbe\r", "FORMAT=16-bit", ""]);
            (splice(b, format..end, value.as_bytes()), format!("format line {value:?}"))
        }
        3 => {
            let value = *rng.pick(&["#?RGBE", "", "#?RADIANCE\x1b[31m", "#?", "\u{feff}#?RADIANCE"]);
            (splice(b, 0..find(b, b"\n", 0).unwrap(), value.as_bytes()), format!("magic {value:?}"))
        }
        4 => {
            let value = *rng.pick(&[
                "PRIMARIES=nan 0 0 0 0 0 0 0",
                "COLORCORR=0 0 0",
                "COLORCORR=-1 1 1",
                "PIXASPECT=0",
                "VIEW=\x07",
            ]);
            let text = format!("{value}\n");
            (splice(b, blank..blank, text.as_bytes()), format!("variable {value:?}"))
        }
        _ => (splice(b, blank..blank + 1, b""), "blank line removed".into()),
    };
    Mutant { bytes, what: format!("header {what}") }
}

fn pfm_edit(src: &Source, rng: &mut Rng) -> Mutant {
    let b = &src.bytes;
    let l1 = find(b, b"\n", 0).unwrap();
    let l2 = find(b, b"\n", l1 + 1).unwrap();
    let l3 = src.header_len - 1;
    let size = String::from_utf8_lossy(&b[l1 + 1..l2]).into_owned();
    let f: Vec<i64> = size.split_whitespace().map(|v| v.parse().unwrap()).collect();
    let (bytes, what) = match rng.below(5) {
        0 => {
            let value = *rng.pick(&["Pf", "pf", "PF\r", "P6", "PF PF", "P"]);
            (splice(b, 0..l1, value.as_bytes()), format!("magic {value:?}"))
        }
        1 => {
            let (x, y) = lying_sizes(rng, f[0], f[1]);
            let text = if rng.below(5) == 0 { format!("{x}\n{y}") } else { format!("{x} {y}") };
            (splice(b, l1 + 1..l2, text.as_bytes()), format!("size {text:?}"))
        }
        2 => {
            let value = *rng.pick(&["1.0", "0", "nan", "-inf", "", "-1e-40", "-1e40", "-1.0 junk", "-0.0", "1e-45"]);
            (splice(b, l2 + 1..l3, value.as_bytes()), format!("scale {value:?}"))
        }
        3 => {
            let header = String::from_utf8_lossy(&b[..src.header_len]).replace('\n', "\r\n");
            (splice(b, 0..src.header_len, header.as_bytes()), "CR LF line ends".into())
        }
        _ => (splice(b, l2 + 1..l3 + 1, b""), "scale line removed".into()),
    };
    Mutant { bytes, what: format!("header {what}") }
}

fn set_i32(b: &mut [u8], at: usize, v: i32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn exr_edit(src: &Source, rng: &mut Rng) -> Mutant {
    let mut b = src.bytes.clone();
    let (attributes, header_len) = exr_attributes(&b);
    let named = |name: &str| attributes.iter().find(|a| a.name == name);
    let what = match rng.below(8) {
        0 | 1 => {
            let name = *rng.pick(&["dataWindow", "displayWindow"]);
            let a = named(name).unwrap();
            let mut window: Vec<i32> = (0..4)
                .map(|i| i32::from_le_bytes(b[a.value_at + 4 * i..a.value_at + 4 * i + 4].try_into().unwrap()))
                .collect();
            let lie = match rng.below(6) {
                0 => {
                    window[1] = 1 << 24;
                    "ymin 2^24"
                }
                1 => {
                    window.swap(1, 3);
                    "ymin > ymax"
                }
                2 => {
                    window = vec![0, 0, 99_999_999, 99_999_999];
                    "1e8 squared"
                }
                3 => {
                    let i = rng.below(4);
                    window[i] += rng.below(7) as i32 - 3;
                    "off by a few"
                }
                4 => {
                    window[rng.below(4)] = *rng.pick(&[i32::MIN, i32::MAX, -1]);
                    "extreme"
                }
                _ => {
                    window[rng.below(4)] = rng.next() as i32;
                    "random"
                }
            };
            for (i, v) in window.iter().enumerate() {
                set_i32(&mut b, a.value_at + 4 * i, *v);
            }
            format!("{name} {lie}")
        }
        2 => {
            let a = named("compression").unwrap();
            let v = *rng.pick(&[0u8, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 255]);
            b[a.value_at] = v;
            format!("compression {v}")
        }
        3 => {
            // channels: name\0 pixel-type(i32) pLinear(u8) reserved(3) xSampling(i32) ySampling(i32), then \0.
            let a = named("channels").unwrap();
            let channel = rng.below(3);
            let mut at = a.value_at;
            for _ in 0..channel {
                at = find(&b, b"\0", at).unwrap() + 17;
            }
            let name_end = find(&b, b"\0", at).unwrap();
            match rng.below(3) {
                0 => {
                    let v = *rng.pick(&[0, 1, 2, 3, -1]);
                    set_i32(&mut b, name_end + 1, v);
                    format!("channel {channel} pixel type {v}")
                }
                1 => {
                    let v = *rng.pick(&[0, 2, -1, 1 << 30]);
                    set_i32(&mut b, name_end + 9 + 4 * rng.below(2), v);
                    format!("channel {channel} sampling {v}")
                }
                _ => {
                    b[at] = *rng.pick(&[b'Q', b'A', b'Z', 0x1b]);
                    format!("channel {channel} renamed")
                }
            }
        }
        4 => {
            // The version field's flags: tiled (0x200), long names (0x400), deep (0x800), multi-part (0x1000).
            let flag = *rng.pick(&[0x200u32, 0x400, 0x800, 0x1000, 0xff00_0000]);
            let v = u32::from_le_bytes(b[4..8].try_into().unwrap()) ^ flag;
            b[4..8].copy_from_slice(&v.to_le_bytes());
            format!("version flag {flag:#x}")
        }
        5 => {
            let a = &attributes[rng.below(attributes.len())];
            let v = *rng.pick(&[0, -1, i32::MAX, a.len as i32 + 1, a.len as i32 - 1, 1 << 24]);
            set_i32(&mut b, a.size_at, v);
            format!("{} size {v}", a.name)
        }
        6 => {
            let entries =
                (u64::from_le_bytes(b[header_len..header_len + 8].try_into().unwrap()) as usize - header_len) / 8;
            let entry = rng.below(entries);
            let v = *rng.pick(&[0u64, u64::MAX, b.len() as u64, b.len() as u64 - 4, header_len as u64, 1 << 40]);
            b[header_len + 8 * entry..header_len + 8 * entry + 8].copy_from_slice(&v.to_le_bytes());
            format!("offset table entry {entry} = {v}")
        }
        _ => match named("chromaticities") {
            Some(a) => {
                let i = rng.below(8);
                let v = *rng.pick(&[0.0f32, f32::NAN, -1.0, 1e30, 0.3333]);
                b[a.value_at + 4 * i..a.value_at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
                format!("chromaticities[{i}] = {v}")
            }
            None => {
                let a = named("lineOrder").unwrap();
                let v = rng.byte();
                b[a.value_at] = v;
                format!("lineOrder {v}")
            }
        },
    };
    Mutant { bytes: b, what: format!("header {what}") }
}

/// What became of one run.
enum Outcome {
    Converted,
    /// Refused, with the error's kind (its message with the file name and numbers taken out).
    Refused(String),
    Failed(String),
}

/// Run the binary under `ulimit -v 1000000` (1 GB), killing it if it hangs.
fn run_limited(dir: &Path, args: &[String]) -> Result<std::process::Output, String> {
    let mut child = Command::new("bash")
        .arg("-c")
        .arg("ulimit -v 1000000 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_probecut"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let start = Instant::now();
    loop {
        if child.try_wait().map_err(|e| e.to_string())?.is_some() {
            return child.wait_with_output().map_err(|e| e.to_string());
        }
        if start.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("hung for over {HANG:?}"));
        }
        std::thread::sleep(Duration::from_millis(3));
    }
}

fn run_one(src: &Source, index: usize, root: &Path) -> (String, Outcome, Option<Vec<u8>>) {
    let seed = SEED ^ common_hash(&src.stem()) ^ (index as u64).wrapping_mul(0x2545_F491_4F6C_DD1D);
    let mut rng = Rng::new(seed);
    let mutant = mutate(src, &mut rng);
    let overlay = rng.below(8) == 0;
    let label =
        format!("{} #{index} (seed {seed:#x}, {}{})", src.stem(), mutant.what, if overlay { ", overlay" } else { "" });
    let dir = root.join(format!("{}-{index}", src.stem()));
    std::fs::create_dir_all(dir.join("in")).unwrap();
    let stem = format!("{}-m{index}", src.stem());
    let input = dir.join("in").join(format!("{stem}.{}", src.extension()));
    std::fs::write(&input, &mutant.bytes).unwrap();
    let mut args: Vec<String> =
        ["convert", input.to_str().unwrap(), "-n", &LIGHTS.to_string(), "--no-check", "--out-dir", "out"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    if overlay {
        args.extend(["--overlay", "out/overlay.png", "--overlay-width", "64"].map(String::from));
    }
    let outcome = match run_limited(&dir, &args) {
        Err(e) => Outcome::Failed(e),
        Ok(out) => judge(&dir, &input, &stem, overlay, &out),
    };
    let keep = matches!(outcome, Outcome::Failed(_)).then_some(mutant.bytes);
    std::fs::remove_dir_all(&dir).unwrap();
    (label, outcome, keep)
}

/// FNV-1a, to give each source its own seeds.
fn common_hash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, c| (h ^ c as u64).wrapping_mul(0x100_0000_01b3))
}

/// A control byte a terminal would act on (newlines end lines and are counted apart).
fn has_control(text: &str) -> bool {
    text.chars().any(|c| (c.is_control() && c != '\n') || c == '\u{9b}')
}

fn judge(dir: &Path, input: &Path, stem: &str, overlay: bool, out: &std::process::Output) -> Outcome {
    use std::os::unix::process::ExitStatusExt;
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    if let Some(signal) = out.status.signal() {
        return Outcome::Failed(format!("killed by signal {signal}: {stderr}"));
    }
    if has_control(&stderr) || has_control(&stdout) {
        return Outcome::Failed(format!("control bytes in the output: {stderr:?} {stdout:?}"));
    }
    let top: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    if let Some(stray) = top.iter().find(|n| *n != "in" && *n != "out") {
        return Outcome::Failed(format!("wrote {stray} outside the output directory"));
    }
    let mut written: Vec<String> = match std::fs::read_dir(dir.join("out")) {
        Ok(entries) => entries.map(|e| e.unwrap().file_name().to_string_lossy().into()).collect(),
        Err(_) => Vec::new(),
    };
    written.sort();
    match out.status.code() {
        Some(0) => {
            let mut expected = vec![format!("{stem}-{LIGHTS}.json"), format!("{stem}-{LIGHTS}.pbrt")];
            if overlay {
                expected.push("overlay.png".into());
            }
            expected.sort();
            if written != expected {
                return Outcome::Failed(format!("exit 0 wrote {written:?}, not {expected:?}"));
            }
            match consistent(&dir.join("out"), stem) {
                Ok(()) => Outcome::Converted,
                Err(e) => Outcome::Failed(format!("exit 0 but {e}")),
            }
        }
        Some(1) => {
            let name = input.display().to_string();
            if stderr.trim_end().lines().count() != 1 || !stderr.ends_with('\n') {
                return Outcome::Failed(format!("refused in other than one line: {stderr:?}"));
            }
            if !stderr.contains(&name) {
                return Outcome::Failed(format!("the refusal does not name the file: {stderr:?}"));
            }
            if !written.is_empty() {
                return Outcome::Failed(format!("refused but left {written:?}"));
            }
            Outcome::Refused(error_kind(&stderr, &name))
        }
        code => Outcome::Failed(format!("exit {code:?}: {stderr}")),
    }
}

/// The refusal's reason without the file name and numbers: `PFM file is truncated or corrupt`.
fn error_kind(stderr: &str, name: &str) -> String {
    let rest = stderr.trim_end().split_once(name).map(|(_, r)| r).unwrap_or(stderr);
    let reason = rest.trim_start_matches([':', ' ']);
    let head: String = reason.split([':', '(', ';', ',']).next().unwrap_or("").chars().take(60).collect();
    let mut kind = String::new();
    for c in head.trim().chars().map(|c| if c.is_ascii_digit() { '#' } else { c }) {
        if !(c == '#' && kind.ends_with('#')) {
            kind.push(c);
        }
    }
    kind
}

fn finite_array(v: &Value, n: usize, what: &str) -> Result<Vec<f64>, String> {
    let a = v.as_array().ok_or(format!("{what} is not an array: {v}"))?;
    let xs: Vec<f64> = a.iter().filter_map(Value::as_f64).filter(|x| x.is_finite()).collect();
    if xs.len() != n || a.len() != n {
        return Err(format!("{what} is not {n} finite numbers: {v}"));
    }
    Ok(xs)
}

/// The JSON and pbrt outputs of a successful run: finite numbers, at least one light, unit
/// directions, and energies that add up (`lights_energy_rgb` is the sum of the lights'
/// region energies; with `--intensity sum` and nothing culled it is also the lights' `rgb`
/// summed and the probe's `energy_rgb`).
fn consistent(out: &Path, stem: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(out.join(format!("{stem}-{LIGHTS}.json"))).map_err(|e| e.to_string())?;
    let doc: Value = serde_json::from_str(&text).map_err(|e| format!("the JSON does not parse: {e}"))?;
    let lights = doc["lights"].as_array().ok_or("no lights array")?;
    if lights.is_empty() || lights.len() > LIGHTS {
        return Err(format!("{} lights", lights.len()));
    }
    if doc["partition"]["made"].as_u64() != Some(lights.len() as u64) {
        return Err(format!("partition.made {} for {} lights", doc["partition"]["made"], lights.len()));
    }
    let probe = finite_array(&doc["probe"]["energy_rgb"], 3, "probe.energy_rgb")?;
    let energy = finite_array(&doc["lights_energy_rgb"], 3, "lights_energy_rgb")?;
    let intensity = finite_array(&doc["lights_intensity_rgb"], 3, "lights_intensity_rgb")?;
    let mut sum = [0.0; 3];
    let mut fractions = 0.0;
    for (i, light) in lights.iter().enumerate() {
        let d = finite_array(&light["direction"], 3, &format!("light {i} direction"))?;
        let rgb = finite_array(&light["rgb"], 3, &format!("light {i} rgb"))?;
        let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if (norm - 1.0).abs() > 1e-9 {
            return Err(format!("light {i} direction of length {norm}"));
        }
        if rgb.iter().any(|&c| c < 0.0) {
            return Err(format!("light {i} rgb {rgb:?}"));
        }
        let omega =
            light["solid_angle"].as_f64().filter(|w| w.is_finite() && *w > 0.0 && *w <= 4.0 * std::f64::consts::PI);
        omega.ok_or(format!("light {i} solid angle {}", light["solid_angle"]))?;
        let fraction = light["energy_fraction"].as_f64().filter(|f| f.is_finite() && (0.0..=1.0 + 1e-12).contains(f));
        fractions += fraction.ok_or(format!("light {i} energy fraction {}", light["energy_fraction"]))?;
        for c in 0..3 {
            sum[c] += rgb[c];
        }
    }
    if fractions > 1.0 + 1e-9 {
        return Err(format!("energy fractions sum to {fractions}"));
    }
    let scale = probe.iter().chain(&energy).fold(0.0f64, |m, x| m.max(x.abs()));
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-9 * scale);
    if !close(&sum, &intensity) || !close(&sum, &energy) || !close(&energy, &probe) {
        return Err(format!(
            "energies disagree: lights' rgb {sum:?}, intensity {intensity:?}, lights {energy:?}, probe {probe:?}"
        ));
    }
    pbrt_consistent(
        &std::fs::read_to_string(out.join(format!("{stem}-{LIGHTS}.pbrt"))).map_err(|e| e.to_string())?,
        lights.len(),
    )
}

/// One `LightSource "distant"` line per light, every number in them a finite float.
fn pbrt_consistent(text: &str, lights: usize) -> Result<(), String> {
    let sources: Vec<&str> = text.lines().filter(|l| l.trim_start().starts_with("LightSource")).collect();
    if sources.len() != lights {
        return Err(format!("{} LightSource lines for {lights} lights", sources.len()));
    }
    for line in sources {
        for token in line.split(['[', ']', ' ']).filter(|t| t.starts_with(|c: char| c.is_ascii_digit() || c == '-')) {
            if !token.parse::<f32>().is_ok_and(f32::is_finite) {
                return Err(format!("pbrt number {token:?} in {line}"));
            }
        }
    }
    // Comments may quote the file (`EXPOSURE=inf ... treated as 1`); statements may not.
    let statements = text.lines().filter(|l| !l.trim_start().starts_with('#'));
    let mut words = statements.flat_map(|l| l.split(|c: char| !c.is_ascii_alphanumeric())).map(str::to_ascii_lowercase);
    if let Some(bad) = words.find(|w| ["inf", "nan", "infinity"].contains(&w.as_str())) {
        return Err(format!("the pbrt file says {bad}"));
    }
    Ok(())
}

/// The probes and how many mutations each gets: more for the small files, which are
/// quick to convert, so that the whole test stays well under two minutes on two cores.
fn sources() -> Vec<Source> {
    let mut sources = vec![
        Source::new(common::shipped("quarry_01_latlong.hdr"), 200),
        Source::new(common::shipped("quarry_01_angular_derived.hdr"), 100),
    ];
    {
        let shared = common::shared_probes();
        for (name, runs) in [
            ("grace_latlong_256.hdr", 700),
            ("office_piz_latlong.exr", 200),
            ("grace_latlong.exr", 250),
            ("grace_latlong_256_derived.pfm", 700),
            ("beach_angular_320_derived.pfm", 450),
        ] {
            sources.push(Source::new(shared.join(name), runs));
        }
    }
    sources
}

#[test]
fn seeded_mutations_convert_cleanly_or_are_refused_in_one_line() {
    let sources = sources();
    let jobs: Vec<(usize, usize)> =
        sources.iter().enumerate().flat_map(|(s, src)| (0..src.runs).map(move |i| (s, i))).collect();
    let root = tempfile::tempdir().unwrap();
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::with_capacity(jobs.len()));
    let start = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                while let Some(&(s, i)) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let result = run_one(&sources[s], i, root.path());
                    results.lock().unwrap().push(result);
                }
            });
        }
    });
    let results = results.into_inner().unwrap();
    let (mut converted, mut kinds, mut failures) = (0, BTreeMap::<String, usize>::new(), Vec::new());
    let keep = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mutations");
    // Only this run's failing inputs: an earlier run's would pass for today's.
    let _ = std::fs::remove_dir_all(&keep);
    for (label, outcome, bytes) in results {
        match outcome {
            Outcome::Converted => converted += 1,
            Outcome::Refused(kind) => *kinds.entry(kind).or_default() += 1,
            Outcome::Failed(why) => {
                if let Some(bytes) = bytes {
                    std::fs::create_dir_all(&keep).unwrap();
                    let name = label.split(' ').take(2).collect::<String>().replace('#', "-");
                    std::fs::write(keep.join(name), bytes).unwrap();
                }
                failures.push(format!("{label}: {}", why.trim_end()));
            }
        }
    }
    let refused: usize = kinds.values().sum();
    eprintln!(
        "mutations: {} runs in {:.1} s: {converted} converted, {refused} refused, {} failed",
        jobs.len(),
        start.elapsed().as_secs_f64(),
        failures.len()
    );
    for (kind, count) in &kinds {
        eprintln!("  {count:5} refused: {kind}");
    }
    failures.sort();
    for f in &failures {
        eprintln!("FAILED {f}");
    }
    assert!(converted > 0 && refused > 0, "the mutations should both pass and fail: {converted} / {refused}");
    assert!(
        failures.is_empty(),
        "{} of {} mutations failed (inputs in {}):\n{}",
        failures.len(),
        jobs.len(),
        keep.display(),
        failures.join("\n")
    );
}
