//! Invariants of the code base, checked on the tracked files (ARCHITECTURE.md,
//! "Invariants", names the test that holds each):
//! - the repository stands alone: no tracked file (docs, comments, tests,
//!   scripts) points at files outside it;
//! - every `SPEC §N` or `SPEC §N.M` that a file cites is a section of
//!   `docs/model.md`, the model of record whose numbering the code's
//!   references follow;
//! - no source file outside the tests passes [`MAX_LINES`] lines;
//! - the agent's decision code sees the terrain only through its window
//!   (`agent/src/window.rs`), never the whole terrain;
//! - the model crates depend on no transport, directly or through another
//!   peg crate.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Spellings of places outside the repository. Built from pieces so that
/// this file does not contain them itself.
fn outside_paths() -> Vec<String> {
    let shared = "shared";
    vec![
        format!("../{shared}"),
        format!("/{}/{shared}", "work"),
        format!("{shared}/SPEC"),
        format!("{shared}/CONTRACT"),
        format!("{shared}/seed"),
        format!("{shared}/reference"),
        format!("{}.md", "SPEC"),
        format!("{}.md", "CONTRACT"),
        format!("thesis{}", ".txt"),
        format!("/{}/", "work"),
    ]
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ lives in the workspace root")
        .to_path_buf()
}

/// The tracked files (`git ls-files`), relative to the root.
fn tracked_files(root: &Path) -> Vec<PathBuf> {
    let out = Command::new("git")
        .arg("-c")
        .arg(format!("safe.directory={}", root.display()))
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output()
        .expect("git is needed to list the tracked files (run the tests from a clone)");
    assert!(
        out.status.success(),
        "git ls-files failed in {}: {}",
        root.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
        .split(|b| *b == 0)
        .filter(|p| !p.is_empty())
        .map(|p| PathBuf::from(String::from_utf8_lossy(p).into_owned()))
        .collect()
}

/// `(line number, spelling)` of every outside path in `text`.
fn outside_mentions(text: &str, spellings: &[String]) -> Vec<(usize, String)> {
    let mut hits = Vec::new();
    for (i, line) in text.lines().enumerate() {
        for s in spellings {
            if line.contains(s.as_str()) {
                hits.push((i + 1, s.clone()));
            }
        }
    }
    hits
}

/// `(line number, section)` of every `SPEC §N`, `SPEC §N.M` or `SPEC N.M`
/// in `text`; a range `§4-6` cites its first section.
fn spec_citations(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut rest = line;
        while let Some(at) = rest.find("SPEC") {
            rest = &rest[at + 4..];
            let after = rest.trim_start();
            let after = after.strip_prefix('§').unwrap_or(after).trim_start();
            let major: String = after.chars().take_while(char::is_ascii_digit).collect();
            if major.is_empty() {
                continue;
            }
            let tail = &after[major.len()..];
            let minor: String = tail
                .strip_prefix('.')
                .map(|t| t.chars().take_while(char::is_ascii_digit).collect())
                .unwrap_or_default();
            out.push((
                i + 1,
                if minor.is_empty() {
                    major
                } else {
                    format!("{major}.{minor}")
                },
            ));
        }
    }
    out
}

/// The section numbers of `docs/model.md`: `## N. Title` and `### N.M Title`.
fn model_sections(text: &str) -> BTreeSet<String> {
    text.lines()
        .filter_map(|l| {
            let title = l.strip_prefix("### ").or_else(|| l.strip_prefix("## "))?;
            let number = title.split_whitespace().next()?.trim_end_matches('.');
            number
                .split('.')
                .all(|p| !p.is_empty() && p.chars().all(|c| c.is_ascii_digit()))
                .then(|| number.to_string())
        })
        .collect()
}

#[test]
fn no_tracked_file_points_outside_the_repository() {
    let root = repo_root();
    let spellings = outside_paths();
    let mut bad = Vec::new();
    let files = tracked_files(&root);
    assert!(files.len() > 50, "only {} tracked files?", files.len());
    for f in &files {
        let Ok(bytes) = std::fs::read(root.join(f)) else {
            continue; // deleted in the work tree
        };
        let Ok(text) = std::str::from_utf8(&bytes) else {
            continue; // pictures and other binary files
        };
        for (line, s) in outside_mentions(text, &spellings) {
            bad.push(format!("{}:{line}: `{s}`", f.display()));
        }
    }
    assert!(
        bad.is_empty(),
        "tracked files point outside the repository (cite docs/model.md or docs/cli.md instead):\n{}",
        bad.join("\n")
    );
}

#[test]
fn every_cited_spec_section_is_in_the_model() {
    let root = repo_root();
    let model = std::fs::read_to_string(root.join("docs/model.md")).expect("docs/model.md");
    let sections = model_sections(&model);
    for n in 1..=10 {
        assert!(
            sections.contains(&n.to_string()),
            "docs/model.md has no section {n}"
        );
    }
    let mut bad = Vec::new();
    let mut cited = 0;
    for f in tracked_files(&root) {
        let Ok(text) = std::fs::read_to_string(root.join(&f)) else {
            continue;
        };
        for (line, s) in spec_citations(&text) {
            cited += 1;
            if !sections.contains(&s) {
                bad.push(format!("{}:{line}: SPEC §{s}", f.display()));
            }
        }
    }
    assert!(
        cited > 100,
        "only {cited} SPEC citations found: is the scan broken?"
    );
    assert!(
        bad.is_empty(),
        "cited sections that docs/model.md does not have:\n{}",
        bad.join("\n")
    );
}

/// The most lines a source file outside the tests may have: past it a
/// file holds more than one concern and is split along its phases.
const MAX_LINES: usize = 800;

/// Whether `f` is test code: an integration test, a test helper crate, or
/// a unit-test module file (`tests.rs`).
fn is_test_code(f: &Path) -> bool {
    f.components().any(|c| c.as_os_str() == "tests")
        || f.file_name().is_some_and(|n| n == "tests.rs")
}

/// The lines of `text` before its unit-test module (`#[cfg(test)]`
/// followed by `mod`), with their numbers.
fn non_test_lines(text: &str) -> Vec<(usize, &str)> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .windows(2)
        .position(|w| w[0].trim() == "#[cfg(test)]" && w[1].trim_start().starts_with("mod "))
        .unwrap_or(lines.len());
    lines[..end]
        .iter()
        .enumerate()
        .map(|(i, l)| (i + 1, *l))
        .collect()
}

/// Whether a line of code (comments aside) names the whole-terrain types.
fn names_whole_terrain(line: &str) -> bool {
    let code = line.split("//").next().unwrap_or("");
    code.split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .any(|word| word == "Terrain" || word == "TerrainView")
}

#[test]
fn no_source_file_passes_the_line_limit() {
    let root = repo_root();
    let mut long = Vec::new();
    let mut seen = 0;
    for f in tracked_files(&root) {
        if f.extension().is_none_or(|e| e != "rs") || is_test_code(&f) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(root.join(&f)) else {
            continue;
        };
        seen += 1;
        let n = text.lines().count();
        if n > MAX_LINES {
            long.push(format!("{}: {n} lines", f.display()));
        }
    }
    assert!(
        seen > 50,
        "only {seen} source files found: is the scan broken?"
    );
    assert!(
        long.is_empty(),
        "source files over {MAX_LINES} lines (split them along their phases):\n{}",
        long.join("\n")
    );
}

#[test]
fn decision_code_sees_only_its_window() {
    let root = repo_root();
    let mut bad = Vec::new();
    let mut seen = 0;
    for f in tracked_files(&root) {
        // The window is the one door to the terrain (the agent process,
        // `agent/process`, attaches to the terrain and builds the window).
        let decision_code = f.starts_with("agent/src")
            && f.extension().is_some_and(|e| e == "rs")
            && f != Path::new("agent/src/window.rs")
            && !is_test_code(&f);
        if !decision_code {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(root.join(&f)) else {
            continue;
        };
        seen += 1;
        for (n, line) in non_test_lines(&text) {
            if names_whole_terrain(line) {
                bad.push(format!("{}:{n}: {}", f.display(), line.trim()));
            }
        }
    }
    assert!(
        seen > 20,
        "only {seen} decision files found: is the scan broken?"
    );
    assert!(
        bad.is_empty(),
        "decision code names the whole terrain (take a `Window`, docs/model.md §3):\n{}",
        bad.join("\n")
    );
}

/// The crates that hold the model and the game core, as (package, folder):
/// they must build without any transport.
const MODEL_CRATES: [(&str, &str); 5] = [
    ("peg-world", "world"),
    ("peg-agent", "agent"),
    ("peg-learner", "learner"),
    ("peg-viz", "viz"),
    ("peg-game", "supervisor/game"),
];

/// Dependencies that carry a transport, a process, sockets or a command
/// line.
const TRANSPORT_DEPS: [&str; 9] = [
    "iceoryx2",
    "iceoryx2-log",
    "bincode",
    "clap",
    "libc",
    "peg-ipc",
    "peg-protocol",
    "peg-hosts",
    "peg-supervisor",
];

/// The names in a manifest's `[dependencies]` table (not dev or build
/// dependencies: those do not ship with the library).
fn dependencies(manifest: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_deps = false;
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_deps = line == "[dependencies]";
            continue;
        }
        if in_deps && !line.is_empty() && !line.starts_with('#') {
            let name = line.split(['=', '.', ' ']).next().unwrap_or("");
            out.push(name.trim().to_string());
        }
    }
    out
}

/// The folder of a workspace crate from its package name (`peg-world` is
/// `world/`, `peg-game` is `supervisor/game/`), if it is one of the model
/// crates.
fn model_folder(package: &str) -> Option<&'static str> {
    MODEL_CRATES
        .into_iter()
        .find(|(name, _)| *name == package)
        .map(|(_, folder)| folder)
}

#[test]
fn model_crates_depend_on_no_transport() {
    let root = repo_root();
    let mut bad = Vec::new();
    for (krate, folder) in MODEL_CRATES {
        // Follow the model crates' dependencies on each other, so a
        // transport cannot come in through another peg crate either.
        let mut todo = vec![folder];
        let mut seen = BTreeSet::new();
        while let Some(c) = todo.pop() {
            if !seen.insert(c) {
                continue;
            }
            let path = root.join(c).join("Cargo.toml");
            let manifest = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let deps = dependencies(&manifest);
            assert!(
                !deps.is_empty(),
                "{}: no [dependencies] read",
                path.display()
            );
            for d in deps {
                if TRANSPORT_DEPS.contains(&d.as_str()) {
                    bad.push(format!("{krate} needs {d} (through {c}/Cargo.toml)"));
                }
                if let Some(next) = model_folder(&d) {
                    todo.push(next);
                } else if d.starts_with("peg-") {
                    bad.push(format!(
                        "{krate} depends on {d}, which is not a model crate"
                    ));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "model crates with a transport (move it to ipc/protocol or a process crate):\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_scanners_find_what_they_look_for() {
    let manifest = "[package]\nname = \"x\"\n[dependencies]\nserde.workspace = true\n\
                    png = \"0.18\"\n# iceoryx2 once\n[dev-dependencies]\nclap = \"4\"\n";
    assert_eq!(dependencies(manifest), ["serde", "png"]);
    assert_eq!(model_folder("peg-agent"), Some("agent"));
    assert_eq!(model_folder("peg-game"), Some("supervisor/game"));
    assert_eq!(model_folder("peg-ipc"), None);

    assert!(names_whole_terrain("fn f(t: &Terrain) {"));
    assert!(names_whole_terrain("use peg_world::{Cell, TerrainView};"));
    assert!(!names_whole_terrain("// a Terrain in a comment"));
    assert!(!names_whole_terrain(
        "let terrain_digest = TerrainHeader::new();"
    ));
    let text = "fn a() {}\n#[cfg(test)]\nmod tests {\n    use peg_world::Terrain;\n}\n";
    assert_eq!(non_test_lines(text), [(1, "fn a() {}")]);
    assert!(is_test_code(Path::new("agent/src/policy/tests.rs")));
    assert!(is_test_code(Path::new("world/tests/dem_real.rs")));
    assert!(!is_test_code(Path::new("agent/src/route.rs")));

    let spellings = outside_paths();
    let text = format!("fine\nsee `../{}/{}.md`\n", "shared", "SPEC");
    let hits = outside_mentions(&text, &spellings);
    assert!(
        hits.iter().all(|(l, _)| *l == 2) && hits.len() >= 2,
        "{hits:?}"
    );
    assert!(outside_mentions("docs/model.md §6.4", &spellings).is_empty());

    let cites = spec_citations("a (`SPEC §6.4`), b SPEC 6.5; `SPEC §4-6`, SPEC §10\nSPECIAL\n");
    let got: Vec<&str> = cites.iter().map(|(_, s)| s.as_str()).collect();
    assert_eq!(got, ["6.4", "6.5", "4", "10"]);

    let sections = model_sections("# T\n## 1. Geometry\n### 4.2 Percept\n## Departures\n");
    assert_eq!(
        sections.into_iter().collect::<Vec<_>>(),
        ["1".to_string(), "4.2".to_string()]
    );
}
