//! The component libraries: the standard library compiled into the binary, and `.bgl`
//! files from the folders of `--lib` and `BGL_PATH`.

use crate::diagnostics::{code, Diagnostic, Result};
use crate::source::{FileId, Sources};
use crate::syntax::{ast, parse_file};
use std::path::{Path, PathBuf};

/// The standard library's files, by the name diagnostics show.
pub const STANDARD: [(&str, &str); 6] = [
    (
        "stdlib/mechanical.bgl",
        include_str!("../stdlib/mechanical.bgl"),
    ),
    (
        "stdlib/rotational.bgl",
        include_str!("../stdlib/rotational.bgl"),
    ),
    (
        "stdlib/electrical.bgl",
        include_str!("../stdlib/electrical.bgl"),
    ),
    (
        "stdlib/hydraulic.bgl",
        include_str!("../stdlib/hydraulic.bgl"),
    ),
    ("stdlib/thermal.bgl", include_str!("../stdlib/thermal.bgl")),
    (
        "stdlib/multibody.bgl",
        include_str!("../stdlib/multibody.bgl"),
    ),
];

/// Parses the standard library and every `.bgl` file in `dirs`.
pub fn load(sources: &mut Sources, dirs: &[PathBuf]) -> Result<Vec<(FileId, ast::File)>> {
    let mut texts: Vec<(String, String)> = STANDARD
        .iter()
        .map(|(n, t)| (n.to_string(), t.to_string()))
        .collect();
    let mut errors = Vec::new();
    for dir in dirs {
        match files_in(dir) {
            Ok(files) => {
                for f in files {
                    match crate::source::read_text(&f) {
                        Ok(t) => texts.push((f.display().to_string(), t)),
                        Err(e) => errors.push(unreadable(&f, &e)),
                    }
                }
            }
            Err(e) => errors.push(unreadable(dir, &e)),
        }
    }
    let mut files = Vec::new();
    for (name, text) in texts {
        let id = sources.add(name, text);
        match parse_file(sources, id) {
            Ok(f) => files.push((id, f)),
            Err(d) => errors.extend(d),
        }
    }
    if errors.is_empty() {
        Ok(files)
    } else {
        Err(errors)
    }
}

fn files_in(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("bgl"))
        .collect();
    files.sort();
    Ok(files)
}

fn unreadable(path: &Path, e: &std::io::Error) -> Diagnostic {
    Diagnostic::error(
        code::USAGE,
        format!("cannot read the library `{}`: {e}", path.display()),
    )
    .help("--lib and BGL_PATH name folders of .bgl files")
}
