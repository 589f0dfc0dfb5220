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
    let mut files = load_standard(sources);
    files.extend(load_folders(sources, dirs)?);
    Ok(files)
}

/// Parses the standard library (which has no errors: a test holds it to that).
pub fn load_standard(sources: &mut Sources) -> Vec<(FileId, ast::File)> {
    STANDARD
        .iter()
        .filter_map(|(name, text)| {
            let id = sources.add(*name, *text);
            parse_file(sources, id).ok().map(|f| (id, f))
        })
        .collect()
}

/// Whether a model file needs a library: an import, or an element whose type is not a
/// bond-graph element, in its model or its own components.
pub fn uses_components(tree: &ast::File) -> bool {
    use crate::graph::ElementKind;
    let models = tree
        .models
        .iter()
        .chain(tree.components.iter().map(|(_, c)| c));
    models.flat_map(|m| &m.statements).any(|st| match st {
        ast::Statement::Import(_) => true,
        ast::Statement::Element(e) => ElementKind::from_name(&ast::dotted(&e.type_name)).is_none(),
        _ => false,
    })
}

/// Parses every `.bgl` file in `dirs`.
pub fn load_folders(sources: &mut Sources, dirs: &[PathBuf]) -> Result<Vec<(FileId, ast::File)>> {
    let mut texts: Vec<(String, String)> = Vec::new();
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
