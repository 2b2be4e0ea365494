//! The library as a user calls it: one call converts, and it gives the CLI's bits;
//! every format of the table is reachable from the command line with no other code.

mod common;

use assert_cmd::Command;
use common::shipped;
use probecut::convert::{Options, load};
use probecut::emit::{self, Document, SourceInfo, Style};
use probecut::output::to_string;
use probecut::partition::Method;
use probecut::probe::read::LayoutChoice;

fn probecut() -> Command {
    Command::cargo_bin("probecut").unwrap()
}

/// `load` + `Options::run` + `Document::new` write exactly what `probecut convert` writes.
#[test]
fn one_library_call_gives_the_cli_bits() {
    let dir = tempfile::tempdir().unwrap();
    for (probe, flags, options) in [
        ("quarry_01_latlong.hdr", vec![], Options { lights: 64, ..Options::default() }),
        (
            "quarry_01_angular_derived.hdr",
            vec!["--method", "variance", "--hemisphere", "+y", "--min-energy", "0.001"],
            Options {
                lights: 37,
                method: Method::Variance,
                hemisphere: Some(glam::DVec3::Y),
                min_energy: Some(0.001),
                ..Options::default()
            },
        ),
    ] {
        let path = shipped(probe);
        let (pbrt, json) = (dir.path().join("a.pbrt"), dir.path().join("a.json"));
        let n = options.lights.to_string();
        let mut args = vec!["convert", path.to_str().unwrap(), "-n", &n, "--no-check"];
        args.extend(flags);
        args.extend(["--pbrt", pbrt.to_str().unwrap(), "--json", json.to_str().unwrap()]);
        let out = probecut().args(&args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

        let loaded = load(&path, LayoutChoice::Auto, false).unwrap();
        let outcome = options.run(&loaded.probe).unwrap();
        let source = SourceInfo {
            path: path.display().to_string(),
            format: loaded.decoded.format.to_string(),
            layout: loaded.probe.layout,
            width: loaded.probe.width,
            height: loaded.probe.height,
        };
        let notes = loaded.notes.iter().chain(&outcome.notes).cloned().collect();
        let doc = Document::new(source, &outcome, &options, Style::default(), notes);
        assert_eq!(to_string(&emit::pbrt::Pbrt, &doc), std::fs::read_to_string(&pbrt).unwrap(), "{probe} pbrt");
        assert_eq!(to_string(&emit::json::Json, &doc), std::fs::read_to_string(&json).unwrap(), "{probe} json");
    }
}

/// Every entry of `emit::FORMATS` is a `--format` value with a default file name
/// `<probe>-<n>.<extension>`, names and extensions unique: a new format needs its
/// module and its table entry, nothing else.
#[test]
fn every_format_in_the_table_is_on_the_command_line() {
    let names: Vec<&str> = emit::FORMATS.iter().map(|f| f.name()).collect();
    let mut unique = names.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "format names repeat: {names:?}");
    let dir = tempfile::tempdir().unwrap();
    let path = shipped("quarry_01_latlong.hdr");
    let mut args =
        vec!["convert".to_string(), path.display().to_string(), "-n".into(), "8".into(), "--no-check".into()];
    args.extend(["--out-dir".into(), dir.path().display().to_string()]);
    for f in emit::FORMATS {
        args.extend(["--format".into(), f.name().to_string()]);
    }
    let out = probecut().args(&args).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in emit::FORMATS {
        let file = dir.path().join(format!("quarry_01_latlong-8.{}", f.extension()));
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert!(text.len() > 100, "{} is nearly empty", file.display());
        assert!(!f.units().is_empty());
    }
    let unknown = probecut().args(["convert", path.to_str().unwrap(), "--format", "nope"]).output().unwrap();
    let err = String::from_utf8_lossy(&unknown.stderr);
    assert!(!unknown.status.success() && names.iter().all(|n| err.contains(n)), "{err}");
}
