//! The seed paper's landing gear (figure 5): equations (12)–(15) and the reference
//! trajectory computed outside bgl.

use crate::common;

use bgl::equations::Style;
use bgl::pipeline::SimulationOptions;
use common::{analyse, assert_identical, assert_same_function, relative_to_range};

/// Equations (12)–(15) of the seed, as printed there.
const SEED: [(&str, &str); 4] = [
    ("dQ2", "SF1-P5/I5"),
    ("dQ9", "P5/I5-P12/I12"),
    ("dP12", "P5/I5*R8-P12/I12*R8+Q9/C9-SE11"),
    ("dP5", "Q2/C2-SE4-P5/I5*R8+P12/I12*R8-Q9/C9"),
];

#[test]
fn campg_equations_are_the_seeds_12_to_15() {
    let a = analyse("examples/landing_gear.bgl");
    let text = bgl::report::equations_text(&a, Style::Campg);
    let lines: Vec<(&str, &str)> = text
        .lines()
        .map(|l| l.split_once(" = ").expect("`lhs = rhs`"))
        .collect();
    assert_eq!(lines.len(), 4, "{text}");
    for (lhs, rhs) in SEED {
        let (_, got) = lines
            .iter()
            .find(|(l, _)| *l == lhs)
            .unwrap_or_else(|| panic!("no equation for {lhs} in\n{text}"));
        assert_identical(got, rhs);
    }
}

#[test]
fn campg_json_names_every_free_symbol() {
    let a = analyse("examples/landing_gear.bgl");
    let values = a.model.constant_values(&[]).expect("parameters evaluate");
    let json = bgl::report::equations_json(&a, Style::Campg, &values);
    let params = json["parameters"].as_object().expect("parameters");
    // Moduli from the laws: I5 = m2, C2 = 1/k2, R8 = b1; SE4 = m2*g is a constant source.
    assert_eq!(params["I5"], 20.0);
    assert_eq!(params["C2"], 1.0 / 2e5);
    assert_eq!(params["R8"], 1500.0);
    assert_eq!(params["SE4"], 20.0 * 9.81);
    assert!(
        params.get("SF1").is_none(),
        "SF1 varies with time: it is an input"
    );
    let sf1 = json["inputs"]
        .as_array()
        .expect("inputs")
        .iter()
        .find(|i| i["name"] == "SF1")
        .expect("SF1 is an input");
    assert_same_function(
        sf1["expr"].as_str().expect("expr"),
        "0.1*sin(2*pi*1.5*time)",
    );
    let states: Vec<&str> = json["states"]
        .as_array()
        .expect("states")
        .iter()
        .map(|s| s["name"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(states, ["Q2", "P5", "Q9", "P12"]);
}

#[test]
fn trajectory_matches_the_independent_reference() {
    let a = analyse("examples/landing_gear.bgl");
    let options = SimulationOptions {
        rtol: Some(1e-10),
        atol: Some(1e-12),
        ..SimulationOptions::default()
    };
    let t = common::simulate(&a, &options);
    let reference = common::read("tests/data/reference/landing_gear.csv");
    let mut lines = reference.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert_eq!(
        header[1..],
        t.names.iter().map(String::as_str).collect::<Vec<_>>()[..]
    );
    assert_eq!(
        t.times.len(),
        rows.len(),
        "one row every 0.01 s from 0 to 10"
    );
    for (row, r) in t.times.iter().zip(&rows) {
        assert!((row - r[0]).abs() < 1e-12, "time {row} vs {}", r[0]);
    }
    for (j, name) in header.iter().enumerate().skip(1) {
        let expected: Vec<f64> = rows.iter().map(|r| r[j]).collect();
        let got = t.column(name).expect("column");
        // The bound: within 1e-6 of each state's range at rtol 1e-10.
        let err = relative_to_range(&got, &expected);
        assert!(err < 1e-6, "{name}: {err:e} of its range");
    }
}
