//! Every diagnostic as a user sees it, rendered without colour. Each file in
//! tests/data/errors is one bad model; its snapshot was read and accepted by hand.

use crate::common;

use bgl::diagnostics::{render, to_json};
use bgl::pipeline;
use bgl::source::Sources;

fn diagnose(file: &str) -> (Sources, Vec<bgl::diagnostics::Diagnostic>) {
    let text = common::read(&format!("tests/data/errors/{file}.bgl"));
    let mut sources = Sources::new();
    match pipeline::analyse(&mut sources, &format!("{file}.bgl"), &text) {
        // A model that is valid but likely wrong: its warnings.
        Ok(a) if !a.warnings.is_empty() => (sources, a.warnings),
        Ok(_) => panic!("{file}.bgl should not pass without a word"),
        Err(d) => (sources, d),
    }
}

/// Every bad model in tests/data/errors, in order of name.
fn error_files() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(common::root().join("tests/data/errors"))
        .expect("folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bgl"))
        .filter_map(|p| p.file_stem().and_then(|s| s.to_str()).map(str::to_string))
        .collect();
    names.sort();
    names
}

/// Each file's first line names the codes it must produce, in order
/// (`// expect: E0201 E0203`), and its rendering is a snapshot read by a person: a new bad
/// model is a new file, not new code.
#[test]
fn every_bad_model_gives_its_codes_and_its_snapshot() {
    let files = error_files();
    assert!(files.len() >= 17, "{files:?}");
    for file in files {
        let text = common::read(&format!("tests/data/errors/{file}.bgl"));
        let expected: Vec<&str> = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("// expect:"))
            .unwrap_or_else(|| panic!("{file}.bgl has no `// expect:` header"))
            .split_whitespace()
            .collect();
        let (sources, diags) = diagnose(&file);
        let codes: Vec<String> = diags.iter().map(|d| d.code.id()).collect();
        assert_eq!(codes, expected, "{file}.bgl");
        insta::assert_snapshot!(file.as_str(), render(&diags, &sources, false));
    }
}

#[test]
fn every_diagnostic_has_a_code_a_label_and_help() {
    for file in [
        "syntax_missing_semicolon",
        "unknown_names",
        "wrong_bond_count",
        "causal_conflict",
        "end_mismatch",
        "bad_numbers",
    ] {
        let (_, diags) = diagnose(file);
        for d in diags {
            assert!(
                d.code.id().starts_with('E') && d.code.id().len() == 5,
                "{d:?}"
            );
            assert!(
                d.labels.iter().any(|l| l.primary),
                "no primary label: {d:?}"
            );
            assert!(d.help.is_some(), "no help: {d:?}");
        }
    }
}

#[test]
fn all_errors_of_a_file_are_reported() {
    let (_, diags) = diagnose("unknown_names");
    let codes: Vec<String> = diags.iter().map(|d| d.code.id()).collect();
    assert_eq!(
        codes,
        ["E0202", "E0203", "E0201", "E0201", "E0208", "E0301"],
        "{diags:#?}"
    );
}

#[test]
fn json_gives_offsets_lines_and_columns() {
    let (sources, diags) = diagnose("causal_conflict");
    let json = to_json(&diags, &sources);
    let d = &json[0];
    assert_eq!(d["code"], "E0401");
    assert_eq!(d["severity"], "error");
    let primary = d["labels"]
        .as_array()
        .expect("labels")
        .iter()
        .find(|l| l["primary"] == true)
        .expect("primary");
    // `1 j;` is line 6 (after the header); the name `j` is at column 5.
    assert_eq!(
        (primary["line"].as_u64(), primary["column"].as_u64()),
        (Some(6), Some(5))
    );
    let text = &sources
        .files()
        .find(|f| f.name == primary["file"])
        .expect("the label's file")
        .text;
    let (s, e) = (
        primary["start"].as_u64().unwrap_or(0) as usize,
        primary["end"].as_u64().unwrap_or(0) as usize,
    );
    assert_eq!(&text[s..e], "j");
}
