//! The `bgl` binary as a user runs it: exit codes, output files, formats.

use crate::common::{self, bgl, stderr, stdout};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bgl-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Writes the model `text` as `name` in `dir`; its path.
fn model_in(dir: &Path, name: &str, text: &str) -> PathBuf {
    let model = dir.join(name);
    std::fs::write(&model, text).expect("the model");
    model
}

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn check_summarises_a_good_model() {
    let o = bgl(&["check", "examples/landing_gear.bgl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        stdout(&o).trim(),
        "LandingGear: 8 elements, 5 junctions, 12 bonds, 4 states (C2.q, I5.p, C9.q, I12.p)"
    );
}

#[test]
fn check_renders_diagnostics_and_exits_1() {
    let o = bgl(&["check", "tests/data/errors/causal_conflict.bgl"]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("[E0401] Error: causal conflict at 1-junction `j`"),
        "{err}"
    );
    assert!(err.contains("causal_conflict.bgl:6:5"), "{err}");
}

#[test]
fn check_json_for_good_and_bad_models() {
    let o = bgl(&["check", "examples/landing_gear.bgl", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    assert_eq!(
        (v["ok"].as_bool(), v["states"].as_u64(), v["bonds"].as_u64()),
        (Some(true), Some(4), Some(12))
    );
    let o = bgl(&[
        "check",
        "tests/data/errors/unknown_names.bgl",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    let diags = v["diagnostics"].as_array().expect("diagnostics");
    assert_eq!(diags.len(), 6);
    let first = &diags[0];
    assert_eq!(first["code"], "E0202");
    let label = &first["labels"][0];
    for key in ["start", "end", "line", "column", "message"] {
        assert!(!label[key].is_null(), "label lacks {key}: {label}");
    }
}

#[test]
fn equations_in_both_styles_and_json() {
    let o = bgl(&["equations", "examples/landing_gear.bgl", "--style", "campg"]);
    assert_eq!(o.status.code(), Some(0));
    let lhs: Vec<String> = stdout(&o)
        .lines()
        .map(|l| l.split(" = ").next().unwrap_or("").to_string())
        .collect();
    assert_eq!(lhs, ["dQ2", "dP5", "dQ9", "dP12"]);
    let o = bgl(&["equations", "examples/landing_gear.bgl"]);
    assert!(stdout(&o).starts_with("der(C2.q) = "), "{}", stdout(&o));
    let o = bgl(&[
        "equations",
        "examples/landing_gear.bgl",
        "--format",
        "json",
        "--set",
        "m2=30",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    for key in ["states", "equations", "parameters", "inputs"] {
        assert!(!v[key].is_null(), "no {key}");
    }
    assert_eq!(v["parameters"]["m2"], 30.0);
    assert_eq!(v["equations"][0]["state"], "C2.q");
}

#[test]
fn simulate_writes_csv_and_plot_files() {
    let dir = scratch("files");
    let csv = dir.join("lg.csv");
    let svg = dir.join("lg.svg");
    let o = bgl(&[
        "simulate",
        "examples/landing_gear.bgl",
        "-o",
        path(&csv),
        "--plot",
        path(&svg),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).is_empty());
    let text = std::fs::read_to_string(&csv).expect("csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,C2.q,I5.p,C9.q,I12.p"));
    assert_eq!(lines.count(), 1001, "every 0.01 s from 0 to 10");
    let plot = std::fs::read_to_string(&svg).expect("svg");
    assert!(plot.starts_with("<svg") && plot.contains("I12.p"));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
}

#[test]
fn simulate_options_override_the_experiment() {
    let o = bgl(&[
        "simulate",
        "examples/landing_gear.bgl",
        "--stop",
        "1",
        "--interval",
        "0.25",
        "--rtol",
        "1e-6",
        "--atol",
        "1e-9",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let times: Vec<String> = stdout(&o)
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap_or("").to_string())
        .collect();
    assert_eq!(times, ["0", "0.25", "0.5", "0.75", "1"]);
}

#[test]
fn set_changes_a_parameter_and_rejects_unknown_names() {
    let base = bgl(&["simulate", "examples/mass_spring_damper.bgl", "--stop", "1"]);
    let heavier = bgl(&[
        "simulate",
        "examples/mass_spring_damper.bgl",
        "--stop",
        "1",
        "--set",
        "F=20",
    ]);
    assert_eq!(heavier.status.code(), Some(0));
    // Linear in F: doubling the force doubles the displacement.
    let last = |o: &Output| -> f64 {
        let out = stdout(o);
        let row = out.lines().last().unwrap_or_default().to_string();
        row.split(',')
            .nth(2)
            .and_then(|v| v.parse().ok())
            .expect("spring.q")
    };
    assert!((last(&heavier) - 2.0 * last(&base)).abs() < 1e-6 * last(&base).abs());
    let o = bgl(&[
        "simulate",
        "examples/mass_spring_damper.bgl",
        "--set",
        "mass=3",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`mass` is not a parameter"),
        "{}",
        stderr(&o)
    );
    let o = bgl(&[
        "simulate",
        "examples/mass_spring_damper.bgl",
        "--set",
        "m=heavy",
    ]);
    assert_eq!(o.status.code(), Some(2));
    // A pair without a name is no pair.
    let o = bgl(&["simulate", "examples/mass_spring_damper.bgl", "--set", "=3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`--set =3` is not NAME=VALUE"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_solver_failure_says_when_and_where_and_leaves_no_file() {
    let dir = scratch("failure");
    let csv = dir.join("out.csv");
    let o = bgl(&[
        "simulate",
        "tests/data/failing/blow_up.bgl",
        "-o",
        path(&csv),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    // The force is infinite at t = 1: the run fails just before.
    let at: f64 = err
        .split("the solver failed at t = ")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap_or(f64::NAN);
    assert!(
        err.contains("[E0501]") && (0.99..=1.0).contains(&at),
        "{err}"
    );
    assert!(err.contains("`mass.p`"), "{err}");
    // What went wrong, in the model's terms.
    assert!(err.contains("`1/(1 - time)` is inf"), "{err}");
    assert!(
        !err.contains("[WARNING]"),
        "SUNDIALS printed on its own: {err}"
    );
    assert!(!csv.exists(), "a failed run left an output file");
    assert_eq!(
        std::fs::read_dir(&dir).expect("dir").count(),
        0,
        "a failed run left a file"
    );
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(bgl(&["check", "no/such/file.bgl"]).status.code(), Some(2));
    assert_eq!(bgl(&["simulate"]).status.code(), Some(2));
    assert_eq!(bgl(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(
        bgl(&["simulate", "examples/lever.bgl", "--stop", "-1"])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn help_shows_examples() {
    let o = bgl(&["--help"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("bgl simulate examples/landing_gear.bgl"));
}

#[test]
fn every_example_checks_and_simulates() {
    let examples = common::example_files();
    for rel in &examples {
        let o = bgl(&["check", rel]);
        assert_eq!(o.status.code(), Some(0), "{rel}: {}", stderr(&o));
        let o = bgl(&["simulate", rel]);
        assert_eq!(o.status.code(), Some(0), "{rel}: {}", stderr(&o));
        assert!(stdout(&o).lines().count() > 2, "{rel} wrote no rows");
    }
}

#[test]
fn causality_lists_strokes_storage_and_loops() {
    let o = bgl(&["causality", "examples/landing_gear.bgl", "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    let bond1 = &v["bonds"][0];
    // The flow source sets bond 1's flow: the stroke is at SF1, which receives the effort.
    assert_eq!(
        (
            bond1["number"].as_u64(),
            bond1["stroke"].as_str(),
            bond1["flow_by"].as_str()
        ),
        (Some(1), Some("SF1"), Some("SF1"))
    );
    assert!(v["storage"]
        .as_array()
        .expect("storage")
        .iter()
        .all(|s| s["causality"] == "integral"));
    let o = bgl(&["causality", "examples/resistive_bridge.bgl"]);
    assert!(
        stdout(&o).contains(
            "algebraic loop through r1, r2, r3 (bonds 2, 3, 4, 5, 6): solved symbolically"
        ),
        "{}",
        stdout(&o)
    );
    let o = bgl(&[
        "causality",
        "examples/geared_inertias.bgl",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    assert_eq!(v["dependent"][0]["state"], "load.p");
}

#[test]
fn summary_as_text_and_json() {
    let o = bgl(&[
        "simulate",
        "examples/arresting_gear.bgl",
        "--set",
        "v0=250",
        "--summary",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    for key in ["final", "min", "t_min", "max", "t_max"] {
        assert!(v["columns"]["E4"][key].is_number(), "E4 lacks {key}");
    }
    let e4 = v["columns"]["E4"]["max"].as_f64().expect("E4 max");
    assert!((e4 - 19793.50).abs() < 20.0, "E4 max {e4}");
    let o = bgl(&["simulate", "examples/bouncing_rope.bgl", "--summary", "-v"]);
    assert!(stdout(&o).starts_with("name"), "{}", stdout(&o));
    assert!(
        stderr(&o).contains("event at t = 0.611620795"),
        "{}",
        stderr(&o)
    );
    // Two states: dense, on CVODE; a DAE goes to IDA.
    assert!(stderr(&o).contains("Bdf, CVODE, dense;"), "{}", stderr(&o));
    let o = bgl(&["simulate", "examples/diode.bgl", "--summary", "-v"]);
    assert!(stderr(&o).contains("IDA, dense;"), "{}", stderr(&o));
    let o = bgl(&[
        "simulate",
        "examples/diode.bgl",
        "--summary",
        "-v",
        "--linear-solver",
        "sparse",
    ]);
    assert!(stderr(&o).contains("IDA, sparse ("), "{}", stderr(&o));
    // Nothing to integrate: no solver's counters, which would be its clock's.
    let o = bgl(&[
        "simulate",
        "tests/data/exports/switches.bgl",
        "--summary",
        "-v",
    ]);
    let err = stderr(&o);
    assert!(err.contains(": nothing to integrate, the outputs"), "{err}");
    assert!(
        !err.contains("steps") && err.contains("event at t = 0.4"),
        "{err}"
    );
}

#[test]
fn writing_to_a_device_writes_through_it() {
    // A rename over /dev/null would replace the device with a file.
    let o = bgl(&["simulate", "examples/lever.bgl", "-o", "/dev/null"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let meta = std::fs::metadata("/dev/null").expect("/dev/null");
    assert!(!meta.is_file(), "/dev/null became a regular file");
}

/// A nonlinear loop whose equation divides by a parameter set to zero cannot settle at
/// the start: the failure names the division, not only the residual that is not a number.
#[test]
fn an_algebraic_loop_that_divides_by_zero_names_the_division() {
    let dir = scratch("loop_by_zero");
    let model = model_in(&dir, "drain.bgl", common::DRAIN);
    let csv = dir.join("out.csv");
    let o = bgl(&[
        "simulate",
        path(&model),
        "--set",
        "line.R=0",
        "-o",
        path(&csv),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("`1/line.R` is inf at t = 0"), "{err}");
    assert!(err.contains("a division by zero"), "{err}");
    assert!(!csv.exists());
}

#[test]
fn an_algebraic_loop_without_a_solution_says_where_and_how_far_off() {
    let dir = scratch("noroot");
    let csv = dir.join("out.csv");
    let o = bgl(&[
        "simulate",
        "tests/data/failing/no_root.bgl",
        "-o",
        path(&csv),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("the solver failed at t = 0"), "{err}");
    assert!(
        err.contains("the algebraic loop through resistor, odd is furthest off")
            && err.contains("residual"),
        "{err}"
    );
    assert!(
        err.contains("no_root.bgl:5:6"),
        "the label points at the loop: {err}"
    );
    assert!(!csv.exists());
}

#[test]
fn linear_analysis_commands() {
    let o = bgl(&[
        "linear",
        "examples/mass_spring_damper.bgl",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    assert_eq!(v["A"][0][1], -200.0);
    assert_eq!(v["inputs"][0], "force.e");
    let o = bgl(&[
        "linear",
        "examples/mass_spring_damper.bgl",
        "--symbolic",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("json");
    assert_eq!(v["A"][0][1], "-k");
    let o = bgl(&["linear", "examples/landing_gear.bgl", "--format", "matlab"]);
    assert!(
        stdout(&o).contains("A = [") && stdout(&o).contains("states = {'C2.q'"),
        "{}",
        stdout(&o)
    );
    let o = bgl(&[
        "tf",
        "examples/mass_spring_damper.bgl",
        "--input",
        "force.e",
        "--output",
        "spring.q",
    ]);
    assert!(stdout(&o).contains("static gain: 0.005"), "{}", stdout(&o));
    let o = bgl(&["modes", "examples/landing_gear.bgl"]);
    assert_eq!(stdout(&o).lines().count(), 5, "{}", stdout(&o));
    // The unit step settles at 1/k.
    let o = bgl(&[
        "step",
        "examples/mass_spring_damper.bgl",
        "--input",
        "force.e",
        "--output",
        "spring.q",
        "--stop",
        "20",
    ]);
    let last: f64 = stdout(&o)
        .lines()
        .last()
        .and_then(|l| l.split(',').nth(1))
        .and_then(|v| v.parse().ok())
        .expect("a value");
    assert!((last - 0.005).abs() < 1e-8, "{last}");
}

#[test]
fn bode_writes_csv_and_plot_and_rejects_unknown_signals() {
    let dir = scratch("bode");
    let (csv, svg) = (dir.join("bode.csv"), dir.join("bode.svg"));
    let o = bgl(&[
        "bode",
        "examples/parallel_rlc.bgl",
        "--input",
        "source.f",
        "--output",
        "capacitor.q",
        "-o",
        path(&csv),
        "--plot",
        path(&svg),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).expect("csv");
    assert_eq!(text.lines().next(), Some("omega,magnitude_db,phase_deg"));
    assert_eq!(text.lines().count(), 201);
    assert!(std::fs::read_to_string(&svg)
        .expect("svg")
        .starts_with("<svg"));
    let o = bgl(&[
        "bode",
        "examples/parallel_rlc.bgl",
        "--input",
        "nothing",
        "--output",
        "capacitor.q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`nothing` is not an input"),
        "{}",
        stderr(&o)
    );
    let o = bgl(&["linear", "examples/bouncing_rope.bgl"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("[E0703]"), "{}", stderr(&o));
    let o = bgl(&["linear", "examples/lever.bgl", "--at", "yesterday"]);
    assert_eq!(o.status.code(), Some(2));
}

/// bgl with its standard output sent to `/dev/full`.
fn bgl_to_full(args: &[&str]) -> Output {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    Command::new(env!("CARGO_BIN_EXE_bgl"))
        .args(args)
        .current_dir(common::root())
        .env("NO_COLOR", "1")
        .stdout(full)
        .output()
        .expect("bgl runs")
}

#[test]
fn a_failed_write_to_standard_output_is_an_error_not_a_panic() {
    for args in [
        &["check", "examples/lever.bgl"][..],
        &["equations", "examples/lever.bgl"],
        &["simulate", "examples/lever.bgl"],
        &["linear", "examples/lever.bgl"],
    ] {
        let o = bgl_to_full(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("E0602"), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn an_output_never_overwrites_the_model_or_another_output() {
    let dir = scratch("clobber");
    let model = dir.join("lever.bgl");
    let text = common::read("examples/lever.bgl");
    std::fs::write(&model, &text).expect("copy");
    let csv = dir.join("out.csv");
    for args in [
        vec!["simulate", path(&model), "-o", path(&model)],
        vec!["simulate", path(&model), "--plot", path(&model)],
        vec![
            "simulate",
            path(&model),
            "-o",
            path(&csv),
            "--plot",
            path(&csv),
        ],
    ] {
        let o = bgl(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains("E0601"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read_to_string(&model).expect("model"), text);
    assert!(!csv.exists());
}

#[test]
fn option_values_out_of_bounds_are_usage_errors() {
    let cases: [&[&str]; 8] = [
        &["simulate", "examples/lever.bgl", "--stop", "1e20"],
        &["simulate", "examples/lever.bgl", "--interval", "1e-12"],
        &["simulate", "examples/lever.bgl", "--stop", "-1"],
        &["simulate", "examples/lever.bgl", "--stop=-1"],
        &[
            "simulate",
            "examples/lever.bgl",
            "--set",
            "m=3",
            "--set",
            "m=4",
        ],
        &["simulate", "examples/lever.bgl", "--max-step", "0"],
        &["check", "examples/lever.bgl", "--lib", "/nonexistent"],
        &["simulate", "examples/lever.bgl", "--frobnicate"],
    ];
    for args in cases {
        let o = bgl(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("E0601"), "{args:?}: {}", stderr(&o));
    }
    let o = bgl(&["simulate", "examples/lever.bgl", "--stop", "1e20"]);
    assert!(stderr(&o).contains("output rows"), "{}", stderr(&o));
    // One error for one bad value, saying what is wrong with it: a tolerance of 0 is not
    // also blamed on the absolute tolerance that follows from it, an infinite stop is
    // not "not after the start", and rows past counting are not "inf output rows".
    for (args, says, not) in [
        (&["--rtol", "0"][..], "the tolerance 0 is not", "absolute"),
        (
            &["--stop", "inf"],
            "the stop time inf is not a finite number",
            "not after",
        ),
        (&["--stop", "1e308"], "more output rows than", "inf"),
        (
            &["--rtol", "2"],
            "the tolerance 2 asks for no correct digit",
            "absolute",
        ),
    ] {
        let mut all = vec!["simulate", "examples/lever.bgl"];
        all.extend(args);
        let o = bgl(&all);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.matches("Error:").count(), 1, "{args:?}: {err}");
        assert!(err.contains(says) && !err.contains(not), "{args:?}: {err}");
    }
}

#[test]
fn linear_analysis_survives_edge_cases() {
    let channel = ["--input", "force.e", "--output", "spring.q"];
    let msd = "examples/mass_spring_damper.bgl";
    let o = bgl(&["linear", msd, "--at", "t=0"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for extra in [
        &["--points", "0"][..],
        &["--points", "18446744073709551615"],
        &["--from", "1e-308", "--to", "1e308"],
    ] {
        let mut args = vec!["bode", msd];
        args.extend(channel);
        args.extend(extra);
        let o = bgl(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    // A model without states has no modes and a constant frequency response.
    let dir = scratch("stateless");
    let model = model_in(
        &dir,
        "divider.bgl",
        "model Divider Se s(e = 10); R r1(R = 1); R r2(R = 3); 1 j;
         bond s -> j; bond j -> r1; bond j -> r2; output Real i = r1.f; end Divider;",
    );
    let o = bgl(&["modes", path(&model)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = bgl(&[
        "bode",
        path(&model),
        "--input",
        "s.e",
        "--output",
        "i",
        "--points",
        "3",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // i = e/(R1 + R2): 1/4 at every frequency, -12.04 dB.
    let db = 20.0 * 0.25f64.log10();
    for line in stdout(&o).lines().skip(1) {
        let m: f64 = line.split(',').nth(1).expect("dB").parse().expect("number");
        assert!((m - db).abs() < 1e-9, "{line}");
    }
}

#[test]
fn a_chattering_law_stops_with_a_diagnostic() {
    let dir = scratch("chatter");
    for p0 in ["0", "0.5"] {
        let model = dir.join("chatter.bgl");
        std::fs::write(
            &model,
            format!(
                "model Chatter Se s(e = if m.p > 0 then -1 else 1); I m(I = 1, p0 = {p0}); 1 j;
                 bond s -> j; bond j -> m; experiment(stop = 2); end Chatter;"
            ),
        )
        .expect("model");
        let csv = dir.join("out.csv");
        let o = bgl(&["simulate", path(&model), "-o", path(&csv)]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("chattering"), "{}", stderr(&o));
        assert!(stderr(&o).contains("m.p > 0"), "{}", stderr(&o));
        assert!(!csv.exists(), "no partial output");
    }
}

#[test]
fn a_byte_order_mark_and_tiny_literals() {
    let dir = scratch("bom");
    let model = dir.join("bom.bgl");
    let text = format!("\u{feff}{}", common::read("examples/lever.bgl"));
    std::fs::write(&model, text).expect("model");
    let o = bgl(&["check", path(&model)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::write(
        &model,
        "model T parameter Real k = 1e-400; Se s(e = k); I m(I = 1); bond s -> m; end T;",
    )
    .expect("model");
    let o = bgl(&["check", path(&model)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("out of range"), "{}", stderr(&o));
}

#[test]
fn each_flag_means_one_thing_everywhere() {
    let dir = scratch("vocabulary");
    let csv = dir.join("out.csv");
    // -o and --output-file are the file in simulate, as in bode and step.
    let o = bgl(&[
        "simulate",
        "examples/lever.bgl",
        "--output-file",
        path(&csv),
        "--tolerance",
        "1e-8",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(csv.exists());
    let step = dir.join("step.csv");
    let o = bgl(&[
        "step",
        "examples/mass_spring_damper.bgl",
        "--input",
        "force.e",
        "--output",
        "spring.q",
        "--rtol",
        "1e-9",
        "--atol",
        "1e-12",
        "-o",
        path(&step),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&step)
        .expect("step")
        .starts_with("time,spring.q"));
}

#[test]
fn ctrl_c_stops_a_run_says_so_and_leaves_no_file() {
    let dir = scratch("interrupt");
    let csv = dir.join("out.csv");
    // Ten million rows: far longer than the test waits.
    let child = Command::new(env!("CARGO_BIN_EXE_bgl"))
        .args([
            "simulate",
            "examples/mass_spring_damper.bgl",
            "--stop",
            "1e5",
            "--interval",
            "0.01",
            "-o",
            path(&csv),
        ])
        .current_dir(common::root())
        .env("NO_COLOR", "1")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("bgl runs");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(sent.success());
    let o = child.wait_with_output().expect("bgl ends");
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("E0603"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_dir(&dir).expect("dir").count(),
        0,
        "an interrupted run left a file"
    );
}

#[test]
fn a_long_run_streams_to_a_closed_pipe_quietly() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_bgl"))
        .args([
            "simulate",
            "examples/mass_spring_damper.bgl",
            "--stop",
            "1e5",
            "--interval",
            "0.01",
        ])
        .current_dir(common::root())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("bgl runs");
    // Read the first rows, then close the pipe, as `| head` does.
    let mut out = child.stdout.take().expect("stdout");
    let mut first = [0u8; 4096];
    use std::io::Read;
    let n = out.read(&mut first).expect("rows");
    assert!(String::from_utf8_lossy(&first[..n]).starts_with("time,mass.p,spring.q"));
    drop(out);
    let o = child.wait_with_output().expect("bgl ends");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn output_closed_before_its_header_ends_quietly() {
    // `bgl simulate m.bgl 2>&1 | head -1`: the reader may be gone before the CSV's header
    // is written; that is the same closed pipe as after a thousand rows.
    for args in [
        &["simulate", "examples/mass_spring_damper.bgl"][..],
        &["simulate", "examples/mass_spring_damper.bgl", "--summary"][..],
        &[
            "sweep",
            "examples/mass_spring_damper.bgl",
            "--set",
            "k=100,200",
        ][..],
        &["equations", "examples/mass_spring_damper.bgl"][..],
    ] {
        let (reader, writer) = std::io::pipe().expect("a pipe");
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_bgl"))
            .args(args)
            .current_dir(common::root())
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .expect("bgl runs");
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).is_empty(), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_library_that_redefines_a_standard_component_is_a_warning() {
    let dir = scratch("shadow");
    std::fs::write(
        dir.join("mech.bgl"),
        "package Mechanical
           component Mass \"my own mass\"
             parameter Real m;  parameter Real g = 0;  port in a;
             I inertia(I = m);  bond a -> inertia;
           end Mass;
         end Mechanical;",
    )
    .expect("library");
    let o = bgl(&[
        "check",
        "examples/landing_gear_components.bgl",
        "--lib",
        path(&dir),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("W0215"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("stdlib/mechanical.bgl"),
        "{}",
        stderr(&o)
    );
    // An empty entry of BGL_PATH names no folder.
    let o = Command::new(env!("CARGO_BIN_EXE_bgl"))
        .args(["check", "examples/lever.bgl"])
        .current_dir(common::root())
        .env("BGL_PATH", "::")
        .output()
        .expect("bgl runs");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn a_value_that_is_not_a_number_is_named_with_what_it_read() {
    let o = bgl(&[
        "simulate",
        "tests/data/failing/nan_sqrt.bgl",
        "-o",
        "/dev/null",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("`sqrt(tank.q)` is NaN"), "{err}");
    assert!(err.contains("`tank.q` = -"), "{err}");
    assert!(err.contains("not a finite number"), "{err}");
    let o = bgl(&["simulate", "examples/lever.bgl", "--rtol", "1e-300"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("below what floating point resolves"));
}

/// A condition that stops being a number mid-run stops the run there, naming it, and
/// writes nothing (the solvers' root search would otherwise take the NaN for "no change",
/// or, inside a search, never return).
#[test]
fn a_condition_that_is_not_a_number_stops_the_run_and_is_named() {
    let out = std::env::temp_dir().join(format!("bgl-nan-condition-{}.csv", std::process::id()));
    let o = common::within(std::time::Duration::from_secs(60), {
        let out = out.clone();
        move || {
            bgl(&[
                "simulate",
                "tests/data/failing/nan_condition.bgl",
                "-o",
                out.to_str().expect("path"),
            ])
        }
    });
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(err.contains("CV_RTFUNC_FAIL"), "{err}");
    assert!(
        err.contains("the condition `sqrt(0.5 - time) < 0.1` is not a number"),
        "{err}"
    );
    // It fails where the root of 0.5 - time is taken of a negative number: after 0.5
    // and within the step that crossed it.
    let at: f64 = err
        .split("failed at t = ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .expect("a time");
    assert!((0.5..0.51).contains(&at), "{err}");
    assert!(!out.exists());
}

/// The completion scripts load in their shells: bash registers `bgl` and offers the
/// commands (zsh and fish are not on every machine; their scripts must name them too).
#[test]
fn completion_scripts_name_every_command() {
    for shell in ["bash", "zsh", "fish"] {
        let out = bgl(&["completions", shell]);
        assert!(out.status.success(), "{shell}");
        let script = String::from_utf8_lossy(&out.stdout);
        for command in ["check", "simulate", "repl", "bode", "completions"] {
            assert!(script.contains(command), "{shell} lacks {command}");
        }
    }
    let dir = std::env::temp_dir().join(format!("bgl-completion-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let script = dir.join("bgl.bash");
    std::fs::write(&script, bgl(&["completions", "bash"]).stdout).expect("the script");
    // What bash would offer after `bgl si`.
    let probe = format!(
        "source {}; COMP_WORDS=(bgl si); COMP_CWORD=1; _bgl bgl si bgl; echo ${{COMPREPLY[@]}}",
        script.display()
    );
    let offered = Command::new("bash")
        .args(["-c", &probe])
        .output()
        .expect("bash runs");
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(String::from_utf8_lossy(&offered.stdout).trim(), "simulate");
}

/// `bgl graph` on every example: Graphviz reads it and draws every element and bond
/// number, and each bond's bar sits where `bgl causality` says effort is received.
#[test]
fn every_example_draws_as_a_graph_graphviz_reads() {
    let examples = common::example_files();
    for rel in &examples {
        let o = bgl(&["graph", rel]);
        assert_eq!(o.status.code(), Some(0), "{rel}: {}", stderr(&o));
        let dot = stdout(&o);
        let causality = bgl(&["causality", rel, "--format", "json"]);
        let json: serde_json::Value = serde_json::from_str(&stdout(&causality)).expect("JSON");
        let bonds = json["bonds"].as_array().expect("bonds");
        // Each bond an edge, its number its label, its bar where effort is received.
        let edges: Vec<&str> = dot.lines().filter(|l| l.contains(" -> ")).collect();
        assert_eq!(edges.len(), bonds.len(), "{rel}");
        let label = |n: &str| {
            dot.lines()
                .find(|l| l.trim_start().starts_with(&format!("{n} [label=")))
                .map(|l| l.to_string())
                .unwrap_or_default()
        };
        for b in bonds {
            let number = b["number"].as_u64().expect("a number");
            let edge = edges
                .iter()
                .find(|e| e.contains(&format!("[label=\"{number}\"")))
                .unwrap_or_else(|| panic!("{rel}: bond {number} is not drawn"));
            let (tail, head) = edge.trim().split_once(" -> ").expect("an edge");
            let head = head.split_whitespace().next().unwrap_or_default();
            let stroke = b["stroke"].as_str().expect("a stroke");
            let at = if edge.contains("arrowtail=tee") {
                tail
            } else {
                head
            };
            assert!(
                label(at).ends_with(&format!("{stroke}\"];"))
                    || label(at).contains(&format!("{stroke}\",")),
                "{rel}: bond {number}'s bar at {} where bgl causality puts it at {stroke}",
                label(at)
            );
        }
        let mut dot_tool = Command::new("dot")
            .arg("-Tsvg")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("Graphviz's dot (scripts/deps installs it)");
        use std::io::Write;
        dot_tool
            .stdin
            .take()
            .expect("stdin")
            .write_all(dot.as_bytes())
            .expect("the graph");
        let drawn = dot_tool.wait_with_output().expect("dot ends");
        assert!(drawn.status.success(), "{rel}: dot refused it: {dot}");
        let svg = String::from_utf8_lossy(&drawn.stdout);
        for b in bonds {
            let number = b["number"].as_u64().expect("a number");
            assert!(
                svg.contains(&format!(">{number}</text>")),
                "{rel}: bond {number} not in the drawing"
            );
        }
    }
}

/// `bgl graph -o g.svg` on every example, components as boxes and expanded: every bond
/// drawn once with its power line, half-arrow and causal bar, the bar at the node `bgl
/// causality` names, every node labelled, no two labels on each other (their extents
/// estimated at 0.6 of the font size a character, a sans-serif's mean advance), and
/// everything inside the picture.
#[test]
fn every_example_draws_as_an_svg_bond_graph() {
    let dir = std::env::temp_dir().join(format!("bgl-graph-svg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    for rel in &common::example_files() {
        let causality = bgl(&["causality", rel, "--format", "json"]);
        let json: serde_json::Value = serde_json::from_str(&stdout(&causality)).expect("JSON");
        let bonds = json["bonds"].as_array().expect("bonds");
        for expand in [true, false] {
            let out = dir.join("g.svg");
            let mut args = vec!["graph", rel, "-o", out.to_str().expect("a path")];
            if expand {
                args.push("--expand");
            }
            let o = bgl(&args);
            assert_eq!(o.status.code(), Some(0), "{rel}: {}", stderr(&o));
            let text = std::fs::read_to_string(&out).expect("the SVG");
            let svg = roxmltree::Document::parse(&text).expect("well-formed SVG");
            let root = svg.root_element();
            let number = |n: roxmltree::Node, a: &str| -> f64 {
                n.attribute(a)
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(f64::NAN)
            };
            let (width, height) = (number(root, "width"), number(root, "height"));
            let drawn: Vec<roxmltree::Node> = svg
                .descendants()
                .filter(|n| n.attribute("class") == Some("bond"))
                .collect();
            // A bond inside a component's box is not drawn when it is folded.
            let names: std::collections::HashSet<&str> = svg
                .descendants()
                .filter_map(|n| n.attribute("data-name"))
                .collect();
            let folded = |name: &str| {
                names
                    .iter()
                    .find(|&&d| d == name || name.starts_with(&format!("{d}.")))
                    .copied()
            };
            for b in bonds {
                let n = b["number"].as_u64().expect("a number").to_string();
                let (from, to) = (
                    b["from"].as_str().expect("from"),
                    b["to"].as_str().expect("to"),
                );
                let (from, to) = (folded(from), folded(to));
                assert!(
                    from.is_some() && to.is_some(),
                    "{rel}: bond {n}'s nodes are not drawn"
                );
                let shown: Vec<_> = drawn
                    .iter()
                    .filter(|g| g.attribute("data-bond") == Some(n.as_str()))
                    .collect();
                if expand || from != to {
                    assert_eq!(shown.len(), 1, "{rel} (expand {expand}): bond {n}");
                } else {
                    assert!(shown.is_empty(), "{rel}: bond {n} inside a box is drawn");
                    continue;
                }
                let g = shown[0];
                let classes: Vec<&str> =
                    g.children().filter_map(|c| c.attribute("class")).collect();
                assert_eq!(
                    classes,
                    ["power", "half-arrow", "stroke", "bond-number"],
                    "{rel}: bond {n}"
                );
                let bar = g
                    .children()
                    .find(|c| c.attribute("class") == Some("stroke"))
                    .and_then(|c| c.attribute("data-end"));
                let at = match bar {
                    Some("tail") => g.attribute("data-tail"),
                    Some("head") => g.attribute("data-head"),
                    _ => None,
                };
                let stroke = b["stroke"].as_str().expect("a stroke");
                assert_eq!(at, folded(stroke), "{rel}: bond {n}'s bar");
            }
            // Labels: node names and bond numbers, as rectangles around their anchors.
            let labels: Vec<(f64, f64, f64, f64, String)> = svg
                .descendants()
                .filter(|n| n.has_tag_name("text"))
                .filter(|n| !matches!(n.attribute("class"), Some("title" | "legend")))
                .map(|t| {
                    let size = number(t, "font-size");
                    let body = t.text().unwrap_or_default().to_string();
                    let w = body.chars().count() as f64 * 0.6 * size;
                    (number(t, "x"), number(t, "y"), w, size, body)
                })
                .collect();
            for (i, a) in labels.iter().enumerate() {
                assert!(
                    a.0 - a.2 / 2.0 >= 0.0
                        && a.0 + a.2 / 2.0 <= width
                        && a.1 >= 0.0
                        && a.1 <= height,
                    "{rel}: `{}` outside the picture",
                    a.4
                );
                for b in &labels[..i] {
                    let apart = (a.0 - b.0).abs() >= (a.2 + b.2) / 2.0
                        || (a.1 - b.1).abs() >= (a.3 + b.3) / 2.0;
                    assert!(apart, "{rel} (expand {expand}): `{}` on `{}`", a.4, b.4);
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every command's `--help` ends with a worked example, and the example runs (in a
/// folder of its own, for the files it writes).
#[test]
fn every_commands_help_has_an_example_that_runs() {
    let dir = std::env::temp_dir().join(format!("bgl-help-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let root = common::root();
    for command in [
        "check",
        "causality",
        "equations",
        "graph",
        "simulate",
        "sweep",
        "linear",
        "tf",
        "modes",
        "bode",
        "step",
        "repl",
        "explain",
    ] {
        let help = stdout(&bgl(&[command, "--help"]));
        assert!(
            help.contains("Example"),
            "`bgl {command} --help` has no example"
        );
        let examples: Vec<&str> = help
            .lines()
            .map(str::trim)
            .filter_map(|l| l.strip_prefix("$ bgl ").or_else(|| l.strip_prefix("bgl ")))
            .filter(|l| !l.starts_with("repl"))
            .collect();
        assert!(
            !examples.is_empty() || command == "repl",
            "{command}: {help}"
        );
        for example in examples {
            // What the shell would run of it: up to `&&` or an explanation in brackets.
            let line = example.split("&&").next().unwrap_or(example);
            let line = line.split("  (").next().unwrap_or(line);
            let args: Vec<String> = line
                .split_whitespace()
                // Single quotes go, as the shell takes them away.
                .map(|a| a.trim_matches('\''))
                .map(|a| match a.strip_prefix("examples/") {
                    Some(f) => root.join("examples").join(f).display().to_string(),
                    None => a.to_string(),
                })
                .collect();
            let o = Command::new(env!("CARGO_BIN_EXE_bgl"))
                .args(&args)
                .current_dir(&dir)
                .output()
                .expect("bgl runs");
            assert_eq!(o.status.code(), Some(0), "`bgl {line}`: {}", stderr(&o));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--vars` keeps the columns asked for, in the run's order, with the values of the whole
/// run; a pattern that matches nothing is a usage error.
#[test]
fn vars_choose_the_columns_of_the_csv_and_the_summary() {
    let all = stdout(&bgl(&[
        "simulate",
        "examples/landing_gear.bgl",
        "--stop",
        "0.5",
    ]));
    let some = bgl(&[
        "simulate",
        "examples/landing_gear.bgl",
        "--stop",
        "0.5",
        "--vars",
        "I12.p,*.q",
    ]);
    assert_eq!(some.status.code(), Some(0), "{}", stderr(&some));
    let some = stdout(&some);
    let header = |csv: &str| -> Vec<String> {
        csv.lines()
            .next()
            .unwrap_or_default()
            .split(',')
            .map(String::from)
            .collect()
    };
    let (full, chosen) = (header(&all), header(&some));
    assert_eq!(chosen, ["time", "C2.q", "C9.q", "I12.p"]);
    for (row_all, row_some) in all.lines().zip(some.lines()).skip(1) {
        let a: Vec<&str> = row_all.split(',').collect();
        let s: Vec<&str> = row_some.split(',').collect();
        for (k, name) in chosen.iter().enumerate() {
            let j = full
                .iter()
                .position(|n| n == name)
                .expect("a column of the whole run");
            assert_eq!(s[k], a[j], "{name}");
        }
    }
    let summary = stdout(&bgl(&[
        "simulate",
        "examples/arresting_gear.bgl",
        "--vars",
        "E*",
        "--summary",
    ]));
    // The columns' table, then (after a blank line) the model's limits.
    let rows: Vec<&str> = summary
        .lines()
        .skip(1)
        .take_while(|l| !l.is_empty())
        .map(|l| l.split_whitespace().next().unwrap_or(""))
        .collect();
    assert_eq!(rows, ["E4", "E9", "E13"]);
    assert!(summary.contains("\nlimit "), "{summary}");
    let o = bgl(&["simulate", "examples/landing_gear.bgl", "--vars", "C2.x"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("did you mean `C2.q`?"),
        "{}",
        stderr(&o)
    );
}

/// A model without states (resistors on a source) is summed up without an empty list.
#[test]
fn a_model_without_states_is_summed_up_plainly() {
    let dir = scratch("stateless");
    let model = dir.join("divider.bgl");
    std::fs::write(
        &model,
        "model Divider\n  Se s(e = 1);  R a(R = 1);  R b(R = 2);  1 j;\n  bond s -> j;  bond j -> a;  bond j -> b;\nend Divider;\n",
    )
    .expect("written");
    let o = bgl(&["check", path(&model)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        stdout(&o).trim(),
        "Divider: 3 elements, 1 junction, 3 bonds, 0 states"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A hint that lists names stops at a dozen: a pattern that matches none of a large
/// model's 2,000 columns gets a line, not all 2,000 names.
#[test]
fn hints_list_a_dozen_names_of_a_large_model() {
    let dir = scratch("many-columns");
    let model = dir.join("chain.bgl");
    std::fs::write(&model, bgl::generate::chain(1000)).expect("written");
    let o = bgl(&["simulate", path(&model), "--stop", "0.1", "--vars", "p1"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("`p1` matches no column of the run"), "{err}");
    assert!(err.contains("m12.p and 1988 more"), "{err}");
    assert!(!err.contains("m13.p"), "{err}");
    assert!(err.len() < 600, "{} bytes: {err}", err.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A plot's tick labels read as numbers are written (`0.018`, not `1.800e-2`), and each
/// panel is named after its column.
#[test]
fn plots_label_their_ticks_readably() {
    let dir = std::env::temp_dir().join(format!("bgl-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let svg = dir.join("lg.svg");
    let csv = dir.join("lg.csv");
    let o = bgl(&[
        "simulate",
        "examples/landing_gear.bgl",
        "--vars",
        "C2.q,I12.p",
        "-o",
        &csv.display().to_string(),
        "--plot",
        &svg.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).expect("the plot");
    let _ = std::fs::remove_dir_all(&dir);
    let labels: Vec<&str> = text
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').and_then(|(_, r)| r.split_once("</text>")))
        .map(|(l, _)| l.trim())
        .collect();
    for wanted in ["C2.q", "I12.p", "time", "0.018", "-150", "10"] {
        assert!(labels.contains(&wanted), "no `{wanted}` in {labels:?}");
    }
    assert!(!labels.iter().any(|l| l.contains("e-")), "{labels:?}");
}

/// The seed's figure 9 from one command: the pendant angle in one panel, the two cable
/// stretches together in another, each axis in its unit from the documentation strings,
/// the shared panel with a legend, every line in its own colour through every row.
#[test]
fn plots_put_joined_columns_in_one_panel_with_units_and_a_legend() {
    let dir = std::env::temp_dir().join(format!("bgl-panels-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let (svg, csv) = (dir.join("fig9.svg"), dir.join("fig9.csv"));
    let o = bgl(&[
        "simulate",
        "examples/arresting_gear.bgl",
        "--vars",
        "THETA,Q4+Q9",
        "--plot",
        &svg.display().to_string(),
        "-o",
        &csv.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).expect("the plot");
    let rows = std::fs::read_to_string(&csv)
        .expect("the CSV")
        .lines()
        .count()
        - 1;
    let _ = std::fs::remove_dir_all(&dir);
    let doc = roxmltree::Document::parse(&text).expect("well-formed SVG");
    let labels = crate::common::svg_texts(&text);
    for wanted in [
        "THETA [deg]",
        "Q4, Q9 [ft]",
        "deg",
        "ft",
        "Q4",
        "Q9",
        "time",
    ] {
        assert!(
            labels.iter().any(|l| l == wanted),
            "no `{wanted}` in {labels:?}"
        );
    }
    // The data lines: long ones, of at most four points a column of pixels (the run has
    // 8851 rows: each column's first, last, lowest and highest are drawn).
    let lines: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline"))
        .filter(|n| {
            n.attribute("points").is_some_and(|p| {
                let count = p.split_whitespace().count();
                count > 100 && count <= (4 * 900).min(rows)
            })
        })
        .filter_map(|n| n.attribute("stroke"))
        .collect();
    assert_eq!(lines.len(), 3, "{lines:?}");
    assert_ne!(lines[1], lines[2], "the shared panel's lines in one colour");
}

/// On a terminal (a pseudo-terminal from `script`), a run longer than a second (this one
/// takes about 3 s here; at 30 s of model time it took 0.8 s and drew no bar) draws a
/// progress bar on standard error, and `-q` silences it; off a terminal there is none.
#[test]
fn a_long_run_shows_progress_on_a_terminal_unless_quiet() {
    let dir = std::env::temp_dir().join(format!("bgl-progress-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let model = dir.join("chain.bgl");
    std::fs::write(&model, bgl::generate::chain(1000)).expect("the model");
    let run = |quiet: bool| {
        let command = format!(
            "{} simulate {} --stop 100 -o /dev/null{}",
            env!("CARGO_BIN_EXE_bgl"),
            model.display(),
            if quiet { " -q" } else { "" }
        );
        let o = Command::new("script")
            .args(["-qec", &command, "/dev/null"])
            .output()
            .expect("script (util-linux) runs");
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let (drawn, quiet) = (run(false), run(true));
    let plain = bgl(&[
        "simulate",
        &model.display().to_string(),
        "--stop",
        "100",
        "-o",
        "/dev/null",
    ]);
    let _ = std::fs::remove_dir_all(&dir);
    // The bar redraws at most 20 times a second, so its last frame may be short of 100 %.
    assert!(drawn.contains("%  ") && drawn.contains('█'), "{drawn:?}");
    assert!(!quiet.contains('%'), "{quiet:?}");
    assert!(stderr(&plain).is_empty(), "{}", stderr(&plain));
}

/// The README's picture of the arresting gear's bond graph is what `bgl graph` draws
/// today (it was looked at when committed; regenerate it with the command the README
/// shows). Its envelope is checked in studies.rs.
#[test]
fn the_readmes_bond_graph_picture_is_current() {
    let o = bgl(&["graph", "examples/arresting_gear.bgl", "--format", "svg"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let committed = std::fs::read_to_string(common::root().join("docs/figures/arresting_gear.svg"))
        .expect("docs/figures/arresting_gear.svg");
    assert!(
        stdout(&o) == committed,
        "regenerate it: bgl graph examples/arresting_gear.bgl -o docs/figures/arresting_gear.svg"
    );
}

/// A model that is valid but likely wrong passes with its warnings (exit 0), and fails
/// before anything runs with `--deny-warnings` (exit 1).
#[test]
fn deny_warnings_makes_warnings_stop_the_command() {
    let model = "tests/data/errors/suspicious.bgl";
    let o = bgl(&["check", model]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("W0216"), "{}", stderr(&o));
    let o = bgl(&["--deny-warnings", "simulate", model, "--stop", "0.1"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stdout(&o).is_empty(), "{}", stdout(&o));
    assert!(stderr(&o).contains("--deny-warnings"), "{}", stderr(&o));
    let o = bgl(&["--deny-warnings", "check", "examples/landing_gear.bgl"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// A run that cannot start, or fails at its first step, prints no CSV on standard
/// output (not even the header), and settings far out of range read as numbers.
#[test]
fn a_run_that_fails_early_prints_no_partial_csv() {
    let model = "examples/mass_spring_damper.bgl";
    for (args, code, says) in [
        (
            &["--stop", "-1e300"][..],
            2,
            "the stop time -1e300 is not after",
        ),
        (
            &["--rtol", "1e-300"][..],
            2,
            "the tolerance 1e-300 is below",
        ),
        (
            &["--interval", "inf"][..],
            2,
            "the output interval inf is not",
        ),
        // 1/m is infinite at the first evaluation.
        (&["--set", "m=0"][..], 1, "`1/m` is inf at t = 0"),
    ] {
        let o = bgl(&[&["simulate", model][..], args].concat());
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert_eq!(stdout(&o), "", "{args:?}");
    }
    // A bad stop time is reported alone: the default interval, a share of the span that
    // is not there, is no mistake of the user's; an interval given is still checked.
    let o = bgl(&["simulate", model, "--stop", "-1"]);
    assert!(!stderr(&o).contains("interval"), "{}", stderr(&o));
    let o = bgl(&["simulate", model, "--stop", "-1", "--interval", "0"]);
    assert!(
        stderr(&o).contains("the output interval 0 is not"),
        "{}",
        stderr(&o)
    );
    // The same run that works still streams its header and rows.
    let o = bgl(&["simulate", model, "--stop", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("time,mass.p,spring.q\n0,0,0\n"));
}

/// `bgl modes` gives each state's participation factor, `|l_i r_i| / Σ |l_j r_j|`. For a
/// mass m, spring k and damper b on one junction, A = [[-b/m, -k], [1/m, 0]] over
/// (p, q): the right eigenvector of λ is (mλ, 1), the left (λ, -k), so the shares are
/// mλ² and k over their sum. With m = 1, k = 9, b = 10 (λ = -1, -9): 1/10 and 9/10 for
/// λ = -1, 9/10 and 1/10 for λ = -9. Undamped or underdamped (|λ|² = k/m), half each:
/// the eigenvector's own sizes (1/(m|λ|) to 1) would say the spring takes no part.
#[test]
fn modes_give_each_states_participation_factor() {
    let dir = scratch("participation");
    let model = dir.join("overdamped.bgl");
    let text = |b: f64| {
        format!(
            "model Overdamped
  parameter Real m = 1, k = 9, b = {b};
  Se push(e = 1); I mass(I = m); C spring(C = 1/k); R damper(R = b); 1 v;
  bond push -> v; bond v -> mass; bond v -> spring; bond v -> damper;
end Overdamped;"
        )
    };
    let shares = |b: f64| -> Vec<(f64, Vec<(String, f64)>)> {
        std::fs::write(&model, text(b)).expect("the model");
        let o = bgl(&["modes", path(&model)]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        stdout(&o)
            .lines()
            .skip(1)
            .map(|line| {
                let re: f64 = line.split_whitespace().next().unwrap().parse().unwrap();
                let part = line.split("  ").last().unwrap();
                let states = part
                    .split(", ")
                    .map(|s| {
                        let (name, share) = s.trim().split_once(" (").unwrap();
                        (
                            name.to_string(),
                            share.trim_end_matches(')').parse().unwrap(),
                        )
                    })
                    .collect();
                (re, states)
            })
            .collect()
    };
    let by = |states: &[(String, f64)], name: &str| {
        states.iter().find(|(n, _)| n == name).map_or(0.0, |s| s.1)
    };
    let over = shares(10.0);
    assert_eq!(over.len(), 2, "{over:?}");
    for (re, states) in &over {
        let (p, q) = if (*re + 1.0).abs() < 1e-9 {
            (0.1, 0.9)
        } else {
            assert!((*re + 9.0).abs() < 1e-9, "{over:?}");
            (0.9, 0.1)
        };
        // Printed to two decimals.
        assert!((by(states, "mass.p") - p).abs() < 0.006, "{over:?}");
        assert!((by(states, "spring.q") - q).abs() < 0.006, "{over:?}");
    }
    for (_, states) in shares(1.0) {
        assert!((by(&states, "mass.p") - 0.5).abs() < 0.006, "{states:?}");
        assert!((by(&states, "spring.q") - 0.5).abs() < 0.006, "{states:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A model whose storage is all fixed by a source (two capacitors across an effort
/// source: derivative causality, no states) and that records nothing has a CSV of its
/// times alone: a header `time`, not `time,` with an empty column that no row fills.
#[test]
fn a_run_without_columns_writes_its_times_alone() {
    let dir = scratch("no-columns");
    let model = model_in(
        &dir,
        "fixed.bgl",
        "model Fixed Se s(e = 1); C c1(C = 1); C c2(C = 2); 0 j;
         bond s -> j; bond j -> c1; bond j -> c2; end Fixed;",
    );
    let o = bgl(&["simulate", path(&model), "--stop", "1", "--interval", "0.5"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stdout(&o), "time\n0\n0.5\n1\n");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--set tyre.k=…` sets the argument the model gives its instance (`Spring tyre(k =
/// k2)`): simulate and sweep give byte for byte what setting `k2`, which only the tyre
/// reads, gives.
#[test]
fn an_instances_argument_is_set_as_the_parameter_it_is_given() {
    let model = "examples/landing_gear_components.bgl";
    let by = |name: &str| {
        let o = bgl(&[
            "simulate",
            model,
            "--set",
            &format!("{name}=3e5"),
            "--stop",
            "0.5",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        stdout(&o)
    };
    let nominal = bgl(&["simulate", model, "--stop", "0.5"]);
    assert_eq!(by("tyre.k"), by("k2"));
    assert_ne!(by("tyre.k"), stdout(&nominal));
    let swept = |name: &str| {
        let values = format!("{name}=2e5,3e5");
        let o = bgl(&[
            "sweep",
            model,
            "--set",
            &values,
            "--summary",
            "max:body.velocity",
            "--stop",
            "0.5",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        stdout(&o)
            .lines()
            .skip(1)
            .map(|l| l.split_once(',').expect("a row").1.to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(swept("tyre.k"), swept("k2"));
}

/// `--set` reaches an element's argument by its full name: the spring's compliance set
/// to 0.01 leaves the mass at rest at F·C = 0.1 m once the damping (b/2m = 1/s) has
/// taken the swing out by t = 60 (e^-60); an argument the element does not take is a
/// usage error that names the one it does, and a misspelt element the law meant.
#[test]
fn set_reaches_an_elements_argument() {
    let o = common::bgl(&[
        "simulate",
        "examples/mass_spring_damper.bgl",
        "--set",
        "spring.C=0.01",
        "--stop",
        "60",
        "--summary",
        "--vars",
        "spring.q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", common::stderr(&o));
    let out = common::stdout(&o);
    let row = out
        .lines()
        .find(|l| l.starts_with("spring.q"))
        .expect("a row");
    let last: f64 = row
        .split_whitespace()
        .nth(1)
        .expect("final")
        .parse()
        .expect("a number");
    assert!((last - 0.1).abs() < 1e-6, "{out}");
    // A usage error (exit 2, nothing on standard output) that says each of `said`.
    let refused = |set: &str, said: &[&str]| {
        let o = common::bgl(&["simulate", "examples/mass_spring_damper.bgl", "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}");
        let err = common::stderr(&o);
        for s in said {
            assert!(err.contains(s), "{set}: {err}");
        }
        assert!(common::stdout(&o).is_empty(), "{set}");
    };
    refused(
        "mass.X=2",
        &[
            "`mass` is an `I` element given no `X`",
            "did you mean `mass.I`?",
        ],
    );
    // A misspelt element is matched against the laws as well as the parameters.
    refused("sprng.C=1", &["did you mean `spring.C`?"]);
    // A value past the range of a double is named as written, not as the infinity it reads as.
    refused("k=1e400", &["`--set k=1e400` is not a finite number"]);
}

/// A model that declares no parameters answers a `--set` name that matches nothing with
/// the element arguments it can set, rather than with "no parameters" alone; one of them
/// is then set: the capacitor charged through the resistor, `q = C·e·(1 − e^(−t/RC))`.
#[test]
fn a_model_without_parameters_names_the_arguments_it_can_set() {
    let dir = scratch("no-parameters");
    let model = model_in(
        &dir,
        "bare.bgl",
        "model Bare Se push(e = 2); C spring(C = 0.5); R drag(R = 1); 1 j;
         bond push -> j; bond j -> spring; bond j -> drag; end Bare;",
    );
    let o = bgl(&["simulate", path(&model), "--set", "zzz=1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("declares no parameters"), "{err}");
    for name in ["push.e", "spring.C", "drag.R"] {
        assert!(err.contains(name), "{name}: {err}");
    }
    let o = bgl(&[
        "simulate",
        path(&model),
        "--set",
        "spring.C=3",
        "--stop",
        "6",
        "--summary",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let last: f64 = out
        .lines()
        .find(|l| l.starts_with("spring.q"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .expect("a final value");
    // BDF's global error at rtol 1e-6 stays within a few times rtol: 1e-5 relative.
    let exact = 3.0 * 2.0 * (1.0 - (-2.0f64).exp());
    assert!(
        (last - exact).abs() < 1e-5 * exact,
        "{last} against {exact}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A DAE's linear form is numeric: `--symbolic` is a usage error that says why, and its
/// modes at a point are found (fed at 0.01 m³/s, the tank's pole at the steady state,
/// −(ρg/A)/(2K·Q + R) with Q = 0.01: −0.01962, printed to the digits the table gives).
#[test]
fn a_daes_symbolic_linear_form_is_refused_its_numeric_one_given() {
    let dir = scratch("dae_linear");
    let model = model_in(&dir, "drain.bgl", common::DRAIN);
    let o = bgl(&["linear", path(&model), "--symbolic"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("this model is a DAE"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("leave out --symbolic"),
        "{}",
        stderr(&o)
    );
    let o = bgl(&[
        "tf",
        path(&model),
        "--input",
        "feed.f",
        "--output",
        "Q",
        "--symbolic",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = bgl(&["modes", path(&model), "--at", "steady", "--set", "Qin=0.01"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stdout(&o).contains("-0.01962 "), "{}", stdout(&o));
}

/// `--set` on a name that is a signal of the model, not a parameter, says what the name
/// is and how to give it a value (not "did you mean `m`?", the nearest parameter by
/// spelling): an input bound to an expression, one bound to a parameter, an output, a
/// declared state whose start is a parameter, and a storage element's state.
#[test]
fn set_on_a_signal_says_what_it_is_and_what_to_set() {
    let dir = scratch("set_signal");
    let file = model_in(
        &dir,
        "signals.bgl",
        "model Signals
  parameter Real m = 2, h = 10, F1 = 3;
  input Real F = 0;  input Real G = F1;
  Se push(e = F + G);  I mass(I = m);  C spring(C = 0.01);  1 v;
  bond push -> v;  bond v -> mass;  bond v -> spring;
  state Real x(start = h);  der(x) = mass.f;
  output Real y = spring.q;
end Signals;",
    );
    for (name, said, hint) in [
        (
            "F",
            "`F` is an input of model `Signals`",
            "input Real F = F0;",
        ),
        (
            "G",
            "`G` is an input of model `Signals`",
            "the parameter `F1`: `--set F1=…`",
        ),
        (
            "y",
            "`y` is an output of model `Signals`",
            "parameters it depends on",
        ),
        (
            "x",
            "`x` is a state of model `Signals`",
            "the parameter `h`: `--set h=…`",
        ),
        (
            "spring.q",
            "`spring.q` is not a parameter",
            "`--set spring.q0=…`",
        ),
        ("mass.p", "`mass.p` is not a parameter", "`--set mass.p0=…`"),
    ] {
        let set = format!("{name}=1");
        let o = bgl(&["simulate", path(&file), "--set", &set]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(said) && e.contains(hint), "{name}: {e}");
        assert!(!e.contains("did you mean"), "{name}: {e}");
    }
}

/// A parameter set for a run that makes a modulus unphysical is warned of as the same
/// value written in the model is (W0217), with a note that it comes from the run's
/// values: a negative stiffness runs with the warning; a mass of zero fails, and the
/// warning comes with the solver's failure, whose likely cause it is. A value that was
/// already suspicious as written is not warned of twice.
#[test]
fn a_modulus_made_unphysical_by_set_is_warned_of() {
    let run = |model: &str, set: &str| {
        let o = bgl(&["simulate", model, "--set", set, "--summary"]);
        (o.status.code(), stderr(&o))
    };
    let msd = "examples/mass_spring_damper.bgl";
    let (code, e) = run(msd, "k=-5");
    assert_eq!(code, Some(0), "{e}");
    assert!(
        e.contains("[W0217] Warning: C `spring` has modulus -0.2"),
        "{e}"
    );
    assert!(e.contains("with the parameters as set for this run"), "{e}");
    let (code, e) = run(msd, "m=0");
    assert_eq!(code, Some(1), "{e}");
    assert!(
        e.contains("[E0501]") && e.contains("I `mass` has modulus 0"),
        "{e}"
    );
    let (_, e) = run(msd, "k=300");
    assert!(!e.contains("W0217"), "{e}");
    let dir = scratch("modulus_as_set");
    let leaky = model_in(
        &dir,
        "leaky.bgl",
        "model Leaky
  parameter Real b = 1;
  Se s(e = 1);  R leak(R = -5);  I m(I = b);  1 j;
  bond s -> j;  bond j -> leak;  bond j -> m;
end Leaky;",
    );
    let (_, e) = run(path(&leaky), "b=2");
    assert_eq!(e.matches("[W0217]").count(), 1, "{e}");
    assert!(!e.contains("as set for this run"), "{e}");
}
