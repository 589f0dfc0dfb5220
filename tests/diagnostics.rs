//! Every diagnostic as a user sees it, rendered without colour. Each file in
//! tests/data/errors is one bad model; its snapshot was read and accepted by hand.

mod common;

use bgl::diagnostics::{render, to_json};
use bgl::pipeline;
use bgl::source::Sources;

fn diagnose(file: &str) -> (Sources, Vec<bgl::diagnostics::Diagnostic>) {
    let text = common::read(&format!("tests/data/errors/{file}.bgl"));
    let mut sources = Sources::new();
    match pipeline::analyse(&mut sources, &format!("{file}.bgl"), &text) {
        Ok(_) => panic!("{file}.bgl should not pass"),
        Err(d) => (sources, d),
    }
}

fn rendered(file: &str) -> String {
    let (sources, diags) = diagnose(file);
    render(&diags, &sources, false)
}

macro_rules! snapshot {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                insta::assert_snapshot!(stringify!($name), rendered(stringify!($name)));
            }
        )*
    };
}

snapshot!(
    syntax_missing_semicolon,
    unknown_names,
    bond_to_parameter,
    wrong_bond_count,
    two_port_direction,
    causal_conflict,
    causal_ring,
    singular,
    bad_numbers,
    end_mismatch,
    unbalanced_junction,
    nonlinear_laws,
    tables,
    inverse_law,
    components,
    recursive,
    port_direction,
);

#[test]
fn every_error_file_has_a_snapshot_test() {
    let listed = [
        "syntax_missing_semicolon",
        "unknown_names",
        "bond_to_parameter",
        "wrong_bond_count",
        "two_port_direction",
        "causal_conflict",
        "causal_ring",
        "singular",
        "bad_numbers",
        "end_mismatch",
        "unbalanced_junction",
        "nonlinear_laws",
        "tables",
        "inverse_law",
        "components",
        "recursive",
        "port_direction",
    ];
    for entry in std::fs::read_dir(common::root().join("tests/data/errors")).expect("folder") {
        let path = entry.expect("entry").path();
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        assert!(
            listed.contains(&stem.as_str()),
            "{stem}.bgl has no snapshot test"
        );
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
    // `1 j;` is line 5; the name `j` is at column 5.
    assert_eq!(
        (primary["line"].as_u64(), primary["column"].as_u64()),
        (Some(5), Some(5))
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
