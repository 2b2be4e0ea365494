//! The layering rule of docs/architecture.md, checked: a library module may use
//! only the modules listed before it in that page's order (and itself). The order
//! is read from the page, so the rule and the document cannot drift apart.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The module order: the lines of the fenced block after "## Layers" in
/// docs/architecture.md, each `rank: module module ...`, bottom layer first.
fn layers() -> HashMap<String, usize> {
    let page = std::fs::read_to_string(root().join("docs/architecture.md")).expect("docs/architecture.md");
    let section = page.split("## Layers").nth(1).expect("a '## Layers' section");
    let block = section.split("```").nth(1).expect("a fenced block in '## Layers'");
    let mut rank = HashMap::new();
    for (i, line) in block.lines().filter(|l| l.contains(':')).enumerate() {
        for m in line.split(':').nth(1).unwrap().split_whitespace() {
            rank.insert(m.to_string(), i);
        }
    }
    rank
}

/// Every `.rs` file below `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The top-level modules a source file names as `crate::NAME`, comments left out.
fn uses(text: &str) -> Vec<String> {
    let mut found = Vec::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap();
        for (i, _) in code.match_indices("crate::") {
            let name: String = code[i + 7..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            if !name.is_empty() {
                found.push(name);
            }
        }
    }
    found
}

/// The top-level module a file of src/ belongs to (`src/render/check.rs` -> `render`).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap();
    let first = rel.components().next().unwrap().as_os_str().to_string_lossy().into_owned();
    first.trim_end_matches(".rs").to_string()
}

#[test]
fn modules_use_only_the_layers_below_them() {
    let rank = layers();
    let src = root().join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut upward = Vec::new();
    for file in &files {
        let module = module_of(&src, file);
        // The binary (main.rs, allocator.rs, cli/) sits on top of everything; lib.rs
        // only declares.
        if ["main", "allocator", "lib", "cli"].contains(&module.as_str()) {
            continue;
        }
        let own = *rank.get(&module).unwrap_or_else(|| panic!("module {module} is not in docs/architecture.md"));
        for used in uses(&std::fs::read_to_string(file).unwrap()) {
            let Some(&r) = rank.get(&used) else {
                panic!("{} uses crate::{used}, not in docs/architecture.md", file.display())
            };
            if used != module && r >= own {
                upward.push(format!("{} ({module}) uses {used}", file.strip_prefix(root()).unwrap().display()));
            }
        }
    }
    upward.sort();
    upward.dedup();
    assert!(upward.is_empty(), "uses that do not point down:\n{}", upward.join("\n"));
}

/// The checker itself: it sees a use through a path, ignores comments, and knows every module.
#[test]
fn the_checker_sees_uses_and_skips_comments() {
    assert_eq!(uses("use crate::probe::Probe; // crate::render"), vec!["probe"]);
    assert_eq!(uses("let x = crate::color::add(a, b) + crate::lights::f();"), vec!["color", "lights"]);
    assert!(uses("/// see [`crate::emit::stage`]").is_empty());
    let rank = layers();
    for m in ["alloc", "color", "probe", "partition", "lights", "render", "convert", "emit", "report"] {
        assert!(rank.contains_key(m), "{m} missing from the layer list");
    }
    assert!(rank["color"] < rank["probe"] && rank["lights"] < rank["emit"] && rank["render"] < rank["report"]);
}
