//! Every file of the repository that the README, the docs, the results' READMEs, the job
//! files, the scripts and the sources name exists: a file moved or split leaves no text
//! pointing at where it was. The CHANGELOG is left out: it names files as they were.

use std::path::{Path, PathBuf};

/// Where a path named in the repository's texts may start.
const ROOTS: [&str; 9] = [
    "crates/", "src/", "tools/", "scripts/", "jobs/", "docs/", "benches/", "results/", "tests/",
];
/// The endings of the files those texts name.
const ENDINGS: [&str; 11] = [
    ".rs", ".md", ".toml", ".sh", ".py", ".json", ".jsonl", ".zst", ".png", ".svg", ".in",
];
/// Names that stand for no file on purpose: an example in a docstring, a job a test
/// expects to be missing.
const NOT_FILES: [&str; 3] = ["src/a.rs", "src/a/mod.rs", "tests/jobs/no-such-job.toml"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn is_path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || "_./-".contains(c)
}

/// The repository paths named in `text`: a root, path characters, a known ending.
fn named_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in text.char_indices() {
        let before = text[..i].chars().next_back();
        if before.is_some_and(is_path_char) || !ROOTS.iter().any(|r| text[i..].starts_with(r)) {
            continue;
        }
        let len = text[i..]
            .find(|c: char| !is_path_char(c))
            .unwrap_or(text.len() - i);
        let p = text[i..i + len].trim_end_matches(['.', '/']);
        // An all-capitals component is a placeholder (jobs/NAME.toml, RUN_DIR/...).
        let placeholder = p.split('/').any(|c| {
            let stem = c.split('.').next().unwrap_or("");
            stem.len() > 1 && stem.chars().all(|c| c.is_ascii_uppercase() || c == '_')
        });
        if ENDINGS.iter().any(|e| p.ends_with(e)) && !placeholder {
            out.push(p.to_string());
        }
    }
    out
}

/// The files whose texts are checked.
fn texts() -> Vec<PathBuf> {
    let r = root();
    let mut out = vec![r.join("README.md"), r.join(".ci/run"), r.join("Cargo.toml")];
    for (dir, ending) in [
        ("docs", ".md"),
        ("jobs", ".toml"),
        ("scripts", ""),
        ("benches", ".sh"),
        ("results", "README.md"),
        ("src", ".rs"),
        ("crates", ".rs"),
        ("tools", ".rs"),
        ("tests", ".rs"),
    ] {
        walk(&r.join(dir), ending, &mut out);
    }
    // This file's examples name nothing.
    out.retain(|p| !p.ends_with(file!()));
    out
}

fn walk(dir: &Path, ending: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, ending, out);
        } else if p.to_string_lossy().ends_with(ending) {
            out.push(p);
        }
    }
}

/// The nearest folder above `file` with a Cargo.toml: a crate's texts may name paths
/// inside it.
fn crate_of(file: &Path) -> Option<&Path> {
    file.ancestors()
        .skip(1)
        .find(|d| d.join("Cargo.toml").exists())
}

/// The items named as "`ITEM` in `FILE.rs`" in `text`: (the item's last name, the file).
fn named_items(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (i, _) in text.match_indices("` in `") {
        let Some(open) = text[..i].rfind('`') else {
            continue;
        };
        let item = &text[open + 1..i];
        let rest = &text[i + "` in `".len()..];
        let Some(close) = rest.find('`') else {
            continue;
        };
        let file = &rest[..close];
        let name = item
            .trim_end_matches("()")
            .rsplit("::")
            .next()
            .unwrap_or(item);
        let is_name = !name.is_empty() && name.chars().all(|c| c.is_alphanumeric() || c == '_');
        if is_name && file.ends_with(".rs") {
            out.push((name.to_string(), file.to_string()));
        }
    }
    out
}

#[test]
fn every_file_the_texts_name_exists() {
    let r = root();
    let mut missing = Vec::new();
    let files = texts();
    assert!(files.len() > 100, "only {} texts found", files.len());
    for f in &files {
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        for p in named_paths(&text) {
            let found = r.join(&p).exists() || crate_of(f).is_some_and(|c| c.join(&p).exists());
            if !found && !NOT_FILES.contains(&p.as_str()) {
                missing.push(format!(
                    "{}: {p}",
                    f.strip_prefix(&r).unwrap_or(f).display()
                ));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "named but missing:\n{}",
        missing.join("\n")
    );
}

/// An item a text places in a file ("`fcc_positions` in `crates/engine/src/bed/fcc.rs`")
/// is defined there.
#[test]
fn every_item_the_texts_place_in_a_file_is_there() {
    let r = root();
    let mut wrong = Vec::new();
    for f in texts() {
        let Ok(text) = std::fs::read_to_string(&f) else {
            continue;
        };
        for (name, file) in named_items(&text) {
            let there = std::fs::read_to_string(r.join(&file)).unwrap_or_default();
            let defined = ["fn ", "struct ", "enum ", "trait ", "const ", "type "]
                .iter()
                .any(|k| there.contains(&format!("{k}{name}")));
            if !defined {
                wrong.push(format!(
                    "{}: `{name}` in `{file}`",
                    f.strip_prefix(&r).unwrap_or(&f).display()
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "not defined where named:\n{}",
        wrong.join("\n")
    );
}

/// The scanners find a path after a backtick or a space, and not inside a longer one,
/// a placeholder or a folder; and an item placed in a file.
#[test]
fn named_paths_are_read_as_a_reader_would() {
    let text = "see `crates/engine/src/bed/fcc.rs`, jobs/NAME.toml, runs/src/x.rs, \
                docs/ and results/fcc-turned/report.json.";
    assert_eq!(
        named_paths(text),
        [
            "crates/engine/src/bed/fcc.rs",
            "results/fcc-turned/report.json"
        ]
    );
    assert_eq!(
        named_items("(`fcc_positions` in `crates/engine/src/bed/fcc.rs`), `a::B::c()` in `x.rs`"),
        [
            (
                "fcc_positions".to_string(),
                "crates/engine/src/bed/fcc.rs".to_string()
            ),
            ("c".to_string(), "x.rs".to_string())
        ]
    );
}
