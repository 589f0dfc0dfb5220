//! The documentation's transcripts: each `$ bgl …` line in a code block of the README and
//! of docs/ is run as a shell runs it, and prints what the page shows after it, line for
//! line, up to a line `…` where the page cuts the output short. A command the page shows
//! without output is run and must succeed. Commands on models the page writes out in its
//! text (not files of the project) and REPL sessions are not run here; the REPL's tests
//! cover those.

use crate::common;
use std::path::Path;
use std::process::Command;

/// The pages with transcripts.
const PAGES: [&str; 5] = [
    "README.md",
    "docs/language.md",
    "docs/errors.md",
    "docs/arresting_gear.md",
    "docs/performance.md",
];

/// Each `$ bgl …` command of the page's code blocks (a trailing `  # comment` cut off)
/// with the lines shown after it, up to the next `$ ` line or the block's end.
fn transcripts(page: &str) -> Vec<(String, Vec<String>)> {
    let mut found = Vec::new();
    let mut in_block = false;
    let mut current: Option<(String, Vec<String>)> = None;
    for line in page.lines() {
        if line.starts_with("```") {
            in_block = !in_block;
            found.extend(current.take());
            continue;
        }
        if !in_block {
            continue;
        }
        if let Some(command) = line.strip_prefix("$ ") {
            found.extend(current.take());
            if command.starts_with("bgl ") {
                let command = command.split("  #").next().unwrap_or(command).trim();
                current = Some((command.to_string(), Vec::new()));
            }
        } else if let Some((_, shown)) = current.as_mut() {
            shown.push(line.trim_end().to_string());
        }
    }
    for (_, shown) in &mut found {
        while shown.last().is_some_and(String::is_empty) {
            shown.pop();
        }
    }
    found
}

/// Where the output differs from what the page shows, or `None`.
fn difference(shown: &[String], got: &str) -> Option<String> {
    let got: Vec<&str> = got.lines().map(str::trim_end).collect();
    for (k, line) in shown.iter().enumerate() {
        if line.trim() == "…" {
            return None;
        }
        match got.get(k) {
            Some(g) if g == line => {}
            g => {
                return Some(format!(
                    "line {}: the page shows\n{line}\nbgl prints\n{}",
                    k + 1,
                    g.unwrap_or(&"(nothing)")
                ))
            }
        }
    }
    (got.len() != shown.len()).then(|| {
        format!(
            "the page shows {} lines, bgl prints {}: the next is\n{}",
            shown.len(),
            got.len(),
            got.get(shown.len()).unwrap_or(&"")
        )
    })
}

#[test]
fn every_transcript_in_the_docs_is_what_bgl_prints() {
    let root = common::root();
    let dir = std::env::temp_dir().join(format!("bgl-transcripts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("docs/figures")).expect("scratch folder");
    for shared in ["examples", "tests"] {
        std::os::unix::fs::symlink(root.join(shared), dir.join(shared)).expect("link");
    }
    let bin = Path::new(env!("CARGO_BIN_EXE_bgl"))
        .parent()
        .expect("the binary's folder");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    // The FMU and the C export's driver are compiled; without a compiler they are left.
    let compiler = common::have("cc", &["--version"]);
    let (mut ran, mut wrong) = (0, Vec::new());
    for page in PAGES {
        for (command, shown) in transcripts(&common::read(page)) {
            let on_a_file = command
                .split_whitespace()
                .filter(|w| w.ends_with(".bgl"))
                .all(|f| dir.join(f).exists());
            let compiles = command.contains("--to fmu") || command.contains("--to c ");
            if !on_a_file || command.starts_with("bgl repl") || compiles && !compiler {
                continue;
            }
            let o = Command::new("sh")
                .arg("-c")
                .arg(format!("{command} 2>&1"))
                .env("PATH", &path)
                .env("NO_COLOR", "1")
                .current_dir(&dir)
                .output()
                .expect("sh runs");
            ran += 1;
            let got = String::from_utf8_lossy(&o.stdout);
            if shown.is_empty() {
                if !o.status.success() {
                    wrong.push(format!("{page}: `{command}` failed:\n{got}"));
                }
            } else if let Some(d) = difference(&shown, &got) {
                wrong.push(format!("{page}: `{command}`: {d}"));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(ran >= 25, "only {ran} transcripts found");
    assert!(wrong.is_empty(), "{}", wrong.join("\n\n"));
}
