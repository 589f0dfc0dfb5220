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

/// docs/errors.md has an entry for every code and for no other, and each entry's model
/// gives its code when run as the comment above it says (`bgl check` by default).
#[test]
fn every_code_is_explained_with_a_model_that_gives_it() {
    use bgl::diagnostics::{code, explain};
    let text = common::read("docs/errors.md");
    let headings: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("## "))
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    let mut ids: Vec<String> = code::ALL.iter().map(|c| c.id()).collect();
    ids.sort();
    let mut listed: Vec<String> = headings.iter().map(|h| h.to_string()).collect();
    listed.sort();
    assert_eq!(
        listed, ids,
        "docs/errors.md's entries against diagnostics::code::ALL"
    );
    let dir = std::env::temp_dir().join(format!("bgl-errors-md-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let mut checked = 0;
    for id in &ids {
        let entry = explain(id).unwrap_or_else(|| panic!("no entry for {id}"));
        let Some((before, rest)) = entry.split_once("```bgl\n") else {
            continue;
        };
        let model = rest.split("```").next().expect("a closed block");
        let command = before
            .lines()
            .rev()
            .find_map(|l| l.trim().strip_prefix("<!-- bgl ")?.strip_suffix(" -->"))
            .unwrap_or("check");
        let file = dir.join(format!("{id}.bgl"));
        std::fs::write(&file, model).expect("the example");
        let path = file.display().to_string();
        let mut words = command.split_whitespace();
        let mut args = vec![words.next().unwrap_or("check"), path.as_str()];
        args.extend(words);
        if args[0] == "simulate" {
            args.extend(["-o", "/dev/null"]);
        }
        let o = common::bgl(&args);
        assert!(
            common::stderr(&o).contains(&format!("[{id}]")),
            "docs/errors.md's example for {id} gives: {}",
            common::stderr(&o)
        );
        checked += 1;
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(checked >= 40, "only {checked} examples");
    let o = common::bgl(&["explain", "w0506"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(common::stdout(&o).starts_with("## W0506 Limit failed"));
    assert_eq!(common::bgl(&["explain", "E9999"]).status.code(), Some(2));
}
