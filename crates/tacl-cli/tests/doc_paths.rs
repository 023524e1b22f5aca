//! Every repository path that the README and docs/ name exists: a path that
//! starts with one of the repository's top-level folders (anywhere in the
//! text, code blocks included), and every relative Markdown link, which is
//! read from the linking file's folder.

use std::path::{Path, PathBuf};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// Folders at the top of the repository whose paths the docs name.
const TOP: [&str; 8] = [
    "crates/",
    "configs/",
    "scripts/",
    "docs/",
    "python/",
    "examples/",
    "bench/",
    "assets/",
];

fn is_path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '/' | '-')
}

/// The markdown files that are the project's documentation.
fn doc_files() -> Vec<PathBuf> {
    let root = Path::new(ROOT);
    let mut files = vec![root.join("README.md"), root.join("DEVELOPERS.md")];
    let mut stack = vec![root.join("docs")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// Repository paths in `text`: (line, path). A path followed by a
/// placeholder (`{a,b}`, `$x`, `*`, `<x>`) is a pattern, not a file.
fn repo_paths(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let chars: Vec<(usize, char)> = line.char_indices().collect();
        for (k, &(i, _)) in chars.iter().enumerate() {
            if k > 0 && is_path_char(chars[k - 1].1) {
                continue;
            }
            let rest = &line[i..];
            if !TOP.iter().any(|t| rest.starts_with(t)) {
                continue;
            }
            let len = rest.find(|c: char| !is_path_char(c)).unwrap_or(rest.len());
            if rest[len..].starts_with(['{', '$', '*', '<']) {
                continue;
            }
            let path = rest[..len].trim_end_matches(['.', '-', '/']);
            found.push((n + 1, path.to_string()));
        }
    }
    found
}

/// Relative Markdown link targets in `text`: (line, target without anchor).
fn relative_links(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = rest[..end].split('#').next().unwrap_or("");
            let external = target.contains("://") || target.starts_with("mailto:");
            if !target.is_empty() && !external && !target.contains(' ') {
                found.push((n + 1, target.to_string()));
            }
            rest = &rest[end..];
        }
    }
    found
}

#[test]
fn every_path_the_docs_name_exists() {
    let root = Path::new(ROOT);
    let mut dead = Vec::new();
    let mut checked = 0;
    for file in doc_files() {
        let text = std::fs::read_to_string(&file).unwrap();
        let dir = file.parent().unwrap();
        let shown = file
            .strip_prefix(root)
            .unwrap_or(&file)
            .display()
            .to_string();
        for (line, path) in repo_paths(&text) {
            checked += 1;
            // A doc inside docs/ may also name a path from its own folder.
            if !root.join(&path).exists() && !dir.join(&path).exists() {
                dead.push(format!("{shown}:{line}: {path}"));
            }
        }
        for (line, target) in relative_links(&text) {
            checked += 1;
            if !dir.join(&target).exists() {
                dead.push(format!("{shown}:{line}: link {target}"));
            }
        }
    }
    assert!(
        checked > 200,
        "only {checked} paths found: is the scan broken?"
    );
    assert!(
        dead.is_empty(),
        "dead paths in the docs:\n{}",
        dead.join("\n")
    );
}

#[test]
fn the_scan_finds_paths_and_skips_patterns() {
    let text = "run `configs/experiments/demo.toml`.\nsee crates/tacl-sim/src/, \
                docs/bench/sim-${t}.json and configs/parity-{a,b}.toml; xcrates/no";
    let paths: Vec<String> = repo_paths(text).into_iter().map(|(_, p)| p).collect();
    assert_eq!(
        paths,
        ["configs/experiments/demo.toml", "crates/tacl-sim/src"],
        "{paths:?}"
    );
    let links = relative_links("[a](../README.md#x) [b](https://x.org/a) [c](report.md)");
    let links: Vec<String> = links.into_iter().map(|(_, p)| p).collect();
    assert_eq!(links, ["../README.md", "report.md"]);
}
