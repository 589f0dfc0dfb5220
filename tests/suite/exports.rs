//! Exports, each run by the real third-party tool and compared with `bgl simulate`.
//!
//! Both sides integrate at rtol 1e-10 with different methods (CVODE's BDF in bgl, the
//! other tool's own), so each one's global error stays far below the bound used: a signal
//! agrees when every sample is within 1e-6 of its range over the run, plus 1e-7 of its
//! largest magnitude, plus 1e-11. The second term is for a conserved quantity, which has
//! no range to speak of (the torque-free body's momentum, 0.02 ± 1e-10): what it shows is
//! each integrator's drift, 1e-8 of it in FMPy's CVODE; the third is a hundred times the
//! absolute tolerance bgl holds a variable near zero to (rtol·1e-3).

use super::common::{bgl, have, python_with, root, stderr};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A folder of its own under the system's temporary one, made anew.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bgl-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

/// Writes the model `text` as `name` in `dir`; its path, as the commands take it.
fn model_in(dir: &Path, name: &str, text: &str) -> String {
    let file = dir.join(name);
    std::fs::write(&file, text).expect("the model");
    file.to_string_lossy().into_owned()
}

pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

pub fn parse_csv(text: &str) -> Table {
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| {
                    v.trim()
                        .parse::<f64>()
                        .unwrap_or_else(|_| panic!("{v}: not a number"))
                })
                .collect()
        })
        .collect();
    Table { header, rows }
}

/// Panics unless `other` has `reference`'s columns and rows, each signal within the bound
/// of the module's comment; returns the worst deviation relative to its bound.
pub fn agree(reference: &Table, other: &Table, what: &str) -> f64 {
    assert_eq!(reference.header, other.header, "{what}: the columns");
    assert_eq!(reference.rows.len(), other.rows.len(), "{what}: the rows");
    let mut worst: f64 = 0.0;
    for (j, name) in reference.header.iter().enumerate() {
        let column: Vec<f64> = reference.rows.iter().map(|r| r[j]).collect();
        let lo = column.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = column.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let bound = 1e-6 * (hi - lo) + 1e-7 * lo.abs().max(hi.abs()) + 1e-11;
        for (a, b) in reference.rows.iter().zip(&other.rows) {
            let d = (a[j] - b[j]).abs();
            assert!(
                d <= bound,
                "{what}: {name} at t = {} is {} in bgl and {} in the export (bound {bound:.3e})",
                a[0],
                a[j],
                b[j]
            );
            worst = worst.max(d / bound);
        }
    }
    worst
}

/// `bgl simulate FILE --rtol 1e-10 ARGS…`, as a table.
pub fn simulated(file: &str, args: &[&str], dir: &Path) -> Table {
    let csv = dir.join("bgl.csv");
    let csv_arg = csv.to_string_lossy().into_owned();
    let mut all = vec!["simulate", file, "--rtol", "1e-10", "-o", &csv_arg];
    all.extend(args);
    let o = bgl(&all);
    assert!(o.status.success(), "{file}: {}", stderr(&o));
    parse_csv(&std::fs::read_to_string(&csv).expect("the CSV"))
}

/// Exports `file` to C, compiles it with `cc` and runs the driver with `args`; returns its
/// table and what it said on standard error.
fn run_c(file: &str, dir: &Path, args: &[&str]) -> (Table, String) {
    let out = dir.join("c");
    let o = bgl(&["export", file, "--to", "c", "-o", &out.to_string_lossy()]);
    assert!(o.status.success(), "{file}: {}", stderr(&o));
    let cc = Command::new("cc")
        .args([
            "-O2", "-Wall", "-Werror", "-std=c99", "-o", "model", "main.c", "-lm",
        ])
        .current_dir(&out)
        .output()
        .expect("cc runs");
    assert!(
        cc.status.success(),
        "{file}: cc says {}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = Command::new(out.join("model"))
        .args(args)
        .output()
        .expect("the driver runs");
    assert!(
        run.status.success(),
        "{file}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    (
        parse_csv(&String::from_utf8_lossy(&run.stdout)),
        String::from_utf8_lossy(&run.stderr).into_owned(),
    )
}

/// Every example that is an ODE: the C driver's run agrees with bgl's, and the generated
/// Jacobian with central differences of the generated right-hand side (to 1e-5 of each
/// entry: the closest of steps 1e-2…1e-12, so a law far from linear at one step is
/// checked at another; a wrong entry is off at every step).
#[test]
fn c_exports_of_the_examples_agree_with_bgl() {
    if !have("cc", &["--version"]) {
        return;
    }
    let mut checked = 0;
    for (file, name) in ode_examples() {
        let dir = scratch(&format!("c-{name}"));
        let (table, said) = run_c(&file, &dir, &["--rtol", "1e-10", "--check-jacobian"]);
        agree(&simulated(&file, &[], &dir), &table, &file);
        let errors: Vec<f64> = said
            .lines()
            .filter_map(|l| l.rsplit(": ").next()?.parse().ok())
            .collect();
        assert_eq!(errors.len(), 2, "{file}: {said}");
        assert!(errors.iter().all(|e| *e < 1e-5), "{file}: {said}");
        checked += 1;
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(checked >= 15, "only {checked} examples were checked");
}

/// A parameter given to the driver changes its run as `--set` changes bgl's: the arresting
/// gear at 200 ft/s rather than 250 (events and tables), and its stop time from the
/// command line.
#[test]
fn c_export_parameters_follow_bgl() {
    if !have("cc", &["--version"]) {
        return;
    }
    let dir = scratch("c-parameters");
    let file = "examples/arresting_gear.bgl";
    let (table, _) = run_c(file, &dir, &["--rtol", "1e-10", "v0=200", "--stop", "4"]);
    let reference = simulated(file, &["--set", "v0=200", "--stop", "4"], &dir);
    agree(&reference, &table, "v0 = 200");
    let nominal = simulated(file, &["--stop", "4"], &dir);
    assert_ne!(
        nominal.rows.last(),
        reference.rows.last(),
        "v0 changes the run"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A DAE cannot be written as an explicit ODE: a diagnostic, exit 1, and no files.
#[test]
fn an_export_of_a_dae_is_refused_with_a_diagnostic() {
    let dir = scratch("dae");
    let out = dir.join("out");
    let o = bgl(&[
        "export",
        "examples/diode.bgl",
        "--to",
        "c",
        "-o",
        &out.to_string_lossy(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("[E0801]"), "{}", stderr(&o));
    // The unknown as the model writes it (`bgl equations`), not its CAMP-G name (f2).
    assert!(
        stderr(&o).contains("leave diode.f to solve"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing is written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every ODE example in the examples folder, and the models of tests/data/exports (no
/// states; names the targets reserve), as (file, name).
fn ode_examples() -> Vec<(String, String)> {
    let mut files: Vec<(String, String)> = ["examples", "tests/data/exports"]
        .iter()
        .flat_map(|folder| {
            std::fs::read_dir(root().join(folder))
                .expect("a folder of models")
                .map(|e| e.expect("an entry").path())
                .filter(|p| p.extension().is_some_and(|e| e == "bgl"))
                .map(move |p| {
                    let name = p.file_stem().unwrap().to_string_lossy().into_owned();
                    (format!("{folder}/{name}.bgl"), name)
                })
        })
        .filter(|(_, name)| name != "diode") // the one DAE
        .collect();
    files.sort();
    files
}

/// The Python with FMPy, where a C compiler builds FMUs too; none (the test says what is
/// missing and passes over) otherwise.
fn fmpy_and_cc() -> Option<String> {
    let python = python_with("fmpy")?;
    have("cc", &["--version"]).then_some(python)
}

/// Exports `file` as an FMU, has FMPy validate it (`validate_fmu` must report nothing)
/// and simulate it with its own CVODE (tests/python/run_fmu.py), with `args` (NAME=VALUE
/// start values, `--stop T`); returns its table of `columns`.
fn run_fmu(python: &str, file: &str, dir: &Path, columns: &[String], args: &[&str]) -> Table {
    run_fmu_exported(python, file, &[], dir, columns, args)
}

/// The same with `exported` given to `bgl export` (`--set NAME=VALUE`).
fn run_fmu_exported(
    python: &str,
    file: &str,
    exported: &[&str],
    dir: &Path,
    columns: &[String],
    args: &[&str],
) -> Table {
    let fmu = dir.join("model.fmu");
    let fmu_path = fmu.to_string_lossy();
    let mut export = vec!["export", file, "--to", "fmu", "-o", &fmu_path];
    export.extend(exported);
    let o = bgl(&export);
    assert!(o.status.success(), "{file}: {}", stderr(&o));
    let csv = dir.join("fmu.csv");
    let run = Command::new(python)
        .arg(root().join("tests/python/run_fmu.py"))
        .arg(&fmu)
        .arg(&csv)
        .arg(columns[1..].join(","))
        .args(args)
        .output()
        .expect("python runs");
    assert!(
        run.status.success(),
        "{file}: FMPy says {}",
        String::from_utf8_lossy(&run.stderr)
    );
    parse_csv(&std::fs::read_to_string(&csv).expect("FMPy's CSV"))
}

/// FMPy validates the FMU of every ODE example and its simulation agrees with bgl's, by
/// Model Exchange (FMPy's CVODE) and by Co-Simulation (the FMU's own CVODE, a step per
/// output interval): the landing gear, the arresting gear (events, tables), the sma
/// actuator (a time event).
#[test]
fn fmus_of_the_examples_run_in_fmpy_as_in_bgl() {
    let Some(python) = fmpy_and_cc() else {
        return;
    };
    for (file, name) in ode_examples() {
        let dir = scratch(&format!("fmu-{name}"));
        let reference = simulated(&file, &[], &dir);
        let table = run_fmu(&python, &file, &dir, &reference.header, &[]);
        agree(
            &reference,
            &table,
            &format!("{file} in FMPy (Model Exchange)"),
        );
        let table = run_fmu(&python, &file, &dir, &reference.header, &["--cs"]);
        agree(
            &reference,
            &table,
            &format!("{file} in FMPy (Co-Simulation)"),
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Parameters set through FMPy change the run as `--set` changes bgl's: the aircraft's
/// speed and mass on the arresting gear (its start momentum follows from both).
#[test]
fn fmu_parameters_set_in_fmpy_follow_bgl() {
    let Some(python) = fmpy_and_cc() else {
        return;
    };
    let dir = scratch("fmu-parameters");
    let file = "examples/arresting_gear.bgl";
    let set = ["v0=200", "M=180", "--stop", "5"];
    let reference = simulated(
        file,
        &["--set", "v0=200", "--set", "M=180", "--stop", "5"],
        &dir,
    );
    let table = run_fmu(&python, file, &dir, &reference.header, &set);
    agree(&reference, &table, "v0 = 200, M = 180 in FMPy");
    let table = run_fmu(
        &python,
        file,
        &dir,
        &reference.header,
        &[&set[..], &["--cs"]].concat(),
    );
    agree(
        &reference,
        &table,
        "v0 = 200, M = 180 in FMPy, co-simulated",
    );
    let nominal = simulated(file, &["--stop", "5"], &dir);
    assert_ne!(
        nominal.rows.last(),
        reference.rows.last(),
        "the parameters change the run"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// An instance's argument set on the export (`--set tyre.k=…`) is a parameter of the
/// FMU, which FMPy sets as bgl's `--set` does: the landing gear's tyre stiffer by half.
#[test]
fn an_instances_argument_exported_is_a_parameter_of_the_fmu() {
    let Some(python) = fmpy_and_cc() else {
        return;
    };
    let dir = scratch("fmu-instance-argument");
    let file = "examples/landing_gear_components.bgl";
    let reference = simulated(file, &["--set", "tyre.k=3e5", "--stop", "0.5"], &dir);
    let exported = ["--set", "tyre.k=2e5"];
    let table = run_fmu_exported(
        &python,
        file,
        &exported,
        &dir,
        &reference.header,
        &["tyre.k=3e5", "--stop", "0.5"],
    );
    agree(&reference, &table, "tyre.k = 3e5 in FMPy");
    let nominal = simulated(file, &["--stop", "0.5"], &dir);
    assert_ne!(
        nominal.rows.last(),
        reference.rows.last(),
        "tyre.k changes the run"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bound parameter given a value on the export (`--set a=5` where `a = 2*b`) has that
/// value in the FMU, as in bgl's run, and stays tunable: the FMU once computed it from its
/// binding again, silently exporting a = 2. The discharge q = e^(-t/(R·C)) with R = a,
/// to 1e-6 (FMPy runs at rtol 1e-10; a wrong a is off by 0.2).
#[test]
fn a_bound_parameter_set_on_the_export_keeps_its_value() {
    let Some(python) = fmpy_and_cc() else {
        return;
    };
    let dir = scratch("fmu-bound-parameter");
    let file = model_in(
        &dir,
        "bound.bgl",
        "model Bound
  parameter Real b = 1, a = 2*b;
  C c(C = 1, q0 = 1);  R r(R = a);  0 j;
  bond j -> c;  bond j -> r;
  experiment(stop = 1, interval = 0.5);
end Bound;
",
    );
    let reference = simulated(&file, &["--set", "a=5"], &dir);
    let exported = ["--set", "a=5"];
    let table = run_fmu_exported(&python, &file, &exported, &dir, &reference.header, &[]);
    agree(&reference, &table, "a = 5 exported, in FMPy");
    let last = table.rows.last().expect("rows")[1];
    assert!((last - (-0.2f64).exp()).abs() < 1e-6, "q(1) = {last}");
    let table = run_fmu_exported(&python, &file, &exported, &dir, &reference.header, &["a=2"]);
    let last = table.rows.last().expect("rows")[1];
    assert!(
        (last - (-0.5f64).exp()).abs() < 1e-6,
        "q(1) = {last} with a = 2"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without a C compiler an FMU cannot be built: E0802, exit 2, no file.
#[test]
fn an_fmu_without_a_compiler_is_refused_with_a_diagnostic() {
    let dir = scratch("no-compiler");
    let fmu = dir.join("model.fmu");
    let o = Command::new(env!("CARGO_BIN_EXE_bgl"))
        .args(["export", "examples/landing_gear.bgl", "--to", "fmu", "-o"])
        .arg(&fmu)
        .current_dir(root())
        .env("CC", "no-such-compiler")
        .env("NO_COLOR", "1")
        .output()
        .expect("bgl runs");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("[E0802]"), "{}", stderr(&o));
    assert!(!fmu.exists(), "nothing is written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Exports `file` to Modelica and has rumoca (tests/python/run_modelica.py) simulate it
/// over `reference`'s times with the parameters in `sets`; `None` where rumoca parses the
/// model but cannot simulate it.
fn run_modelica(
    python: &str,
    file: &str,
    dir: &Path,
    reference: &Table,
    sets: &[&str],
) -> Option<Table> {
    let mo = dir.join("model.mo");
    let o = bgl(&[
        "export",
        file,
        "--to",
        "modelica",
        "-o",
        &mo.to_string_lossy(),
    ]);
    assert!(o.status.success(), "{file}: {}", stderr(&o));
    let csv = dir.join("modelica.csv");
    let times: Vec<f64> = reference.rows.iter().map(|r| r[0]).collect();
    let interval = times[1] - times[0];
    let run = Command::new(python)
        .arg(root().join("tests/python/run_modelica.py"))
        .arg(&mo)
        .arg(&csv)
        .arg(reference.header[1..].join(","))
        .args([times[0], *times.last().unwrap(), interval].map(|v| v.to_string()))
        .args(sets)
        .output()
        .expect("python runs");
    let said = String::from_utf8_lossy(&run.stderr);
    match run.status.code() {
        Some(0) => Some(parse_csv(
            &std::fs::read_to_string(&csv).expect("rumoca's CSV"),
        )),
        Some(3) => {
            eprintln!("{file}: {said}");
            None
        }
        _ => panic!("{file}: rumoca cannot read the export: {said}"),
    }
}

/// rumoca simulates the Modelica export of every ODE example (events, tables as `if`
/// chains, quoted names) and agrees with bgl; a model it could only parse would be named
/// here, and there is none today.
#[test]
fn modelica_exports_of_the_examples_run_in_rumoca_as_in_bgl() {
    let Some(python) = python_with("rumoca") else {
        return;
    };
    let mut parsed_only = Vec::new();
    for (file, name) in ode_examples() {
        let dir = scratch(&format!("modelica-{name}"));
        let reference = simulated(&file, &[], &dir);
        match run_modelica(&python, &file, &dir, &reference, &[]) {
            Some(table) => {
                agree(&reference, &table, &format!("{file} in rumoca"));
            }
            None => parsed_only.push(name),
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(parsed_only.is_empty(), "rumoca only parsed {parsed_only:?}");
}

/// A DAE exported to Modelica keeps its algebraic loops as equations, `0 = g(x, z)`, which
/// the tool solves: a tank drained through an orifice and a pipe in series agrees in
/// rumoca with bgl's IDA run within the bounds of this module's comment. (rumoca parses
/// the diode example's export but its initial projection does not converge on the
/// exponential law: that one is checked for what it says.)
#[test]
fn modelica_exports_of_daes_run_in_rumoca_as_in_bgl() {
    let Some(python) = python_with("rumoca") else {
        return;
    };
    let dir = scratch("modelica-dae");
    let drain = model_in(&dir, "drain.bgl", super::common::DRAIN);
    let reference = simulated(&drain, &[], &dir);
    let table = run_modelica(&python, &drain, &dir, &reference, &[]).expect("rumoca runs it");
    agree(&reference, &table, "the drain in rumoca");
    let mo = dir.join("diode.mo");
    let o = bgl(&[
        "export",
        "examples/diode.bgl",
        "--to",
        "modelica",
        "-o",
        &mo.to_string_lossy(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&mo).expect("the export");
    assert!(
        text.contains("  Real 'diode.f'(start = 0);")
            && text.contains("  0 = Is + 'diode.f' - Is*exp("),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A parameter set in rumoca changes the run as `--set` changes bgl's.
#[test]
fn modelica_parameters_set_in_rumoca_follow_bgl() {
    let Some(python) = python_with("rumoca") else {
        return;
    };
    let dir = scratch("modelica-parameters");
    let file = "examples/arresting_gear.bgl";
    let reference = simulated(file, &["--set", "v0=200", "--stop", "5"], &dir);
    let table = run_modelica(&python, file, &dir, &reference, &["v0=200"]).expect("rumoca runs it");
    agree(&reference, &table, "v0 = 200 in rumoca");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Exports `file` to MATLAB (in `style`'s names) and runs its driver in GNU Octave (`octave-cli`), after
/// `setup` (workspace assignments such as `tstop = 4;`); returns `[t x y]` as a table with
/// `header`, and the export's folder.
fn run_octave(
    file: &str,
    dir: &Path,
    setup: &str,
    header: &[String],
    style: &str,
) -> (Table, PathBuf) {
    let out = dir.join(format!("matlab-{style}"));
    let target = out.to_string_lossy();
    let o = bgl(&[
        "export", file, "--to", "matlab", "--style", style, "-o", &target,
    ]);
    assert!(o.status.success(), "{file}: {}", stderr(&o));
    let driver = std::fs::read_dir(&out)
        .expect("the export")
        .map(|e| {
            e.expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .find(|n| n.starts_with("run_"))
        .expect("a driver");
    let script = format!(
        "rtol = 1e-10; plotfile = 'plot.svg'; {setup} {}; M = [t x y]; \
         fid = fopen('octave.csv', 'w'); \
         fprintf(fid, [repmat('%.17g,', 1, columns(M) - 1) '%.17g\\n'], M.'); fclose(fid);",
        driver.trim_end_matches(".m")
    );
    let run = Command::new("octave-cli")
        .args([
            "--no-history",
            "--quiet",
            "--no-window-system",
            "--eval",
            &script,
        ])
        .current_dir(&out)
        .output()
        .expect("octave runs");
    let csv = std::fs::read_to_string(out.join("octave.csv")).unwrap_or_else(|_| {
        panic!(
            "{file}: Octave wrote nothing: {}",
            String::from_utf8_lossy(&run.stderr)
        )
    });
    (parse_csv(&format!("{}\n{csv}", header.join(","))), out)
}

/// Octave runs the MATLAB driver of every ODE example (ode15s from event to event) and its
/// trajectory agrees with bgl's; the driver's plot is written.
#[test]
fn matlab_exports_of_the_examples_run_in_octave_as_in_bgl() {
    if !have("octave-cli", &["--version"]) {
        return;
    }
    for (file, name) in ode_examples() {
        let dir = scratch(&format!("matlab-{name}"));
        let reference = simulated(&file, &[], &dir);
        let (table, out) = run_octave(&file, &dir, "", &reference.header, "element");
        agree(&reference, &table, &format!("{file} in Octave"));
        let plot = std::fs::read_to_string(out.join("plot.svg")).expect("the driver's plot");
        assert!(plot.contains("<svg"), "{file}: the plot is SVG");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// `tstop` and parameters set in Octave's workspace change the run as `--stop` and `--set`
/// change bgl's; the linear model's A, B, C, D are bgl's.
#[test]
fn matlab_exports_take_tstop_and_parameters_and_give_the_matrices() {
    if !have("octave-cli", &["--version"]) {
        return;
    }
    let dir = scratch("matlab-setup");
    let file = "examples/arresting_gear.bgl";
    let reference = simulated(file, &["--set", "v0=200", "--stop", "4"], &dir);
    let setup = "tstop = 4; p = ArrestingGear_parameters(struct('v0', 200));";
    let (table, _) = run_octave(file, &dir, setup, &reference.header, "element");
    agree(&reference, &table, "v0 = 200, tstop = 4 in Octave");

    // In CAMP-G's names, the seed's equations (12)-(15) as `bgl equations` prints them.
    let file = "examples/landing_gear.bgl";
    let reference = simulated(file, &[], &dir);
    let (table, out) = run_octave(file, &dir, "", &reference.header, "campg");
    agree(
        &reference,
        &table,
        "the landing gear in CAMP-G's names in Octave",
    );
    let rhs = std::fs::read_to_string(out.join("LandingGear_rhs.m")).expect("the rhs");
    let o = bgl(&["equations", file, "--style", "campg"]);
    for (i, line) in super::common::stdout(&o).lines().enumerate() {
        let (_, value) = line.split_once(" = ").expect("dX = …");
        assert!(
            rhs.contains(&format!("dx({}) = {value};", i + 1)),
            "{line} in\n{rhs}"
        );
    }

    let file = "examples/mass_spring_damper.bgl";
    let o = bgl(&["linear", file, "--format", "json"]);
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let out = dir.join("linear");
    let o = bgl(&[
        "export",
        file,
        "--to",
        "matlab",
        "-o",
        &out.to_string_lossy(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let script = "[A, B, C, D] = MassSpringDamper_linear(MassSpringDamper_parameters()); \
                  printf('%.17g ', A.', B.', C.', D.');";
    let run = Command::new("octave-cli")
        .args(["--no-history", "--quiet", "--eval", script])
        .current_dir(&out)
        .output()
        .expect("octave runs");
    let values: Vec<f64> = String::from_utf8_lossy(&run.stdout)
        .split_whitespace()
        .map(|v| v.parse().expect("a number"))
        .collect();
    let expected: Vec<f64> = ["A", "B", "C", "D"]
        .iter()
        .flat_map(|m| json[m].as_array().expect("rows").clone())
        .flat_map(|row| row.as_array().expect("a row").clone())
        .map(|v| v.as_f64().expect("a number"))
        .collect();
    assert_eq!(
        values, expected,
        "A, B, C, D from Octave and from `bgl linear`"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A DAE exported to MATLAB runs in Octave's ode15s with the mass matrix diag(1…1, 0…0),
/// its loops' unknowns settled by the export's own Newton iteration where a run starts
/// afresh, and agrees with bgl's IDA run within the bounds of this module's comment: the
/// drain (a tank through an orifice and a pipe) in the model's names and in CAMP-G's, fed
/// as `--set Qin=0.004` sets it; the diode example, which has no state (its unknown
/// settled at each output time); and a capacitor charged through a diode with a knee, an
/// `if` law inside the loop, whose unknown jumps where the knee is crossed (an event:
/// ode15s starts afresh there, the unknown settled in the new mode and its rate given).
#[test]
fn matlab_exports_of_daes_run_in_octave_as_in_bgl() {
    if !have("octave-cli", &["--version"]) {
        return;
    }
    let dir = scratch("matlab-dae");
    let drain = model_in(&dir, "drain.bgl", super::common::DRAIN);
    let reference = simulated(&drain, &[], &dir);
    for style in ["element", "campg"] {
        let (table, _) = run_octave(&drain, &dir, "", &reference.header, style);
        agree(
            &reference,
            &table,
            &format!("the drain in Octave ({style})"),
        );
    }
    let reference = simulated(&drain, &["--set", "Qin=0.004"], &dir);
    let setup = "p = Drain_parameters(struct('Qin', 0.004));";
    let (table, _) = run_octave(&drain, &dir, setup, &reference.header, "element");
    agree(&reference, &table, "the drain fed in Octave");
    let file = "examples/diode.bgl";
    let diode = dir.join("diode");
    std::fs::create_dir_all(&diode).expect("a folder");
    let reference = simulated(file, &[], &diode);
    let (table, _) = run_octave(file, &diode, "", &reference.header, "element");
    agree(&reference, &table, "the diode in Octave");
    let knee = dir.join("knee");
    std::fs::create_dir_all(&knee).expect("a folder");
    let file = model_in(
        &knee,
        "knee.bgl",
        "model Knee \"a capacitor charged through a diode with a knee\"\n\
           Se supply(e = 5*sin(2*pi*50*time)); R line(R = 100);\n\
           R diode(f = if e > 0.6 then (e - 0.6)/10 else 1e-6*e); C cap(C = 1e-4);\n\
           1 loop; bond supply -> loop; bond loop -> line; bond loop -> diode; bond loop -> cap;\n\
           output Real v = cap.e;\n\
           experiment(stop = 0.04, interval = 1e-3);\n\
         end Knee;\n",
    );
    let reference = simulated(&file, &[], &knee);
    let (table, _) = run_octave(&file, &knee, "", &reference.header, "element");
    agree(&reference, &table, "the knee in Octave");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A model without states stops in Octave where it stops in bgl, on an output time
/// (`time >= 0.5`, which holds there and not before) and between two (`i > 0.3`, at 0.3):
/// its driver bisects in time for the first instant the condition holds.
#[test]
fn matlab_exports_of_a_model_without_states_stop_where_bgl_does() {
    if !have("octave-cli", &["--version"]) {
        return;
    }
    for (k, condition) in ["time >= 0.5", "i > 0.3"].iter().enumerate() {
        let dir = scratch(&format!("matlab-stateless-stop-{k}"));
        let file = model_in(
            &dir,
            "ramp.bgl",
            &format!(
                "model Ramp Se s(e = 2*time); R r(R = 2); bond s -> r; output Real i = r.f;\n\
                 stop when {condition}; experiment(stop = 1, interval = 0.25); end Ramp;\n"
            ),
        );
        let reference = simulated(&file, &[], &dir);
        let (table, _) = run_octave(&file, &dir, "", &reference.header, "element");
        agree(
            &reference,
            &table,
            &format!("stop when {condition} in Octave"),
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A `stop when` ends an FMU's run where it ends bgl's: co-simulation ends at the stop
/// time (the FMU's last successful time, 1.42784 s = sqrt(20/9.81) here); Model
/// Exchange terminates at the event, its rows before it agreeing with bgl's.
#[test]
fn fmu_runs_end_at_a_stop_condition() {
    let Some(python) = fmpy_and_cc() else {
        return;
    };
    let dir = scratch("fmu-stop");
    let file = model_in(
        &dir,
        "fall.bgl",
        "model Fall \"a mass falling until it has gone 10 m\"\n\
           Se w(e = 9.81); I m(I = 1); 1 v; bond w -> v; bond v -> m;\n\
           state Real x(start = 0); der(x) = m.f;\n\
           stop when x > 10;\n\
           experiment(stop = 5, interval = 0.1);\n\
         end Fall;\n",
    );
    let reference = simulated(&file, &[], &dir);
    let stop = reference.rows.last().expect("rows")[0];
    assert!(
        (stop - (20.0f64 / 9.81).sqrt()).abs() < 1e-9,
        "bgl stops at {stop}"
    );
    let co = run_fmu(&python, &file, &dir, &reference.header, &["--cs"]);
    agree(&reference, &co, "fall, co-simulated");
    let me = run_fmu(&python, &file, &dir, &reference.header, &[]);
    let (got, want) = (me.rows.len(), reference.rows.len());
    assert!(
        got + 1 >= want && got <= want,
        "Model Exchange ends at the stop: {got} rows"
    );
    let before = Table {
        header: reference.header.clone(),
        rows: reference.rows[..me.rows.len().min(reference.rows.len() - 1)].to_vec(),
    };
    let me_before = Table {
        header: me.header.clone(),
        rows: me.rows[..before.rows.len()].to_vec(),
    };
    agree(&before, &me_before, "fall, Model Exchange");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A capacitor charged through a sharp diode from a 50 Hz sine (the model of
/// `nonlinear::a_relation_true_only_between_steps_is_not_stepped_over`): the diode conducts
/// only within 2 % of each crest, so an integrator whose steps are longer sees it off at
/// both ends of every step. Each export's own integration must still find every window:
/// the C driver (Dormand–Prince at the default rtol 1e-6), the FMU's co-simulation (its
/// CVODE at rtol 1e-10, in FMPy) and the MATLAB driver (ode15s in Octave at rtol 1e-10,
/// over five periods, as Octave is slow), each against RK4 of the same equation with
/// 10⁶ steps per second (10⁷ agree to 3e-10). Tolerances: 1e-3 relative at rtol 1e-6
/// (the global error of 100 switchings; bgl's own is 5e-4), 2e-5 at rtol 1e-10. Missing
/// the crests gave 0 in the C driver and in Octave.
#[test]
fn exports_find_a_relation_true_only_between_steps() {
    if !have("cc", &["--version"]) {
        return;
    }
    let dir = scratch("crest");
    let file = model_in(&dir, "crest.bgl", &super::common::crest_model(4.9, None));
    let reference = |stop: f64| super::common::crest_voltage(4.9, 0.0, stop);
    let last_v = |table: &Table| {
        let j = table.header.iter().position(|h| h == "v").expect("v");
        table.rows.last().expect("rows")[j]
    };
    let check = |what: &str, got: f64, want: f64, tolerance: f64| {
        assert!(
            (got - want).abs() <= tolerance * want,
            "{what}: v = {got}, RK4 {want}"
        );
    };
    let v1 = reference(1.0);
    let (table, _) = run_c(&file, &dir, &[]);
    check("the C driver", last_v(&table), v1, 1e-3);
    if let Some(python) = python_with("fmpy") {
        let columns = ["time".to_string(), "v".to_string()];
        let table = run_fmu(&python, &file, &dir, &columns, &["--cs"]);
        check("the FMU's co-simulation", last_v(&table), v1, 2e-5);
    }
    if have("octave-cli", &["--version"]) {
        let header: Vec<String> = ["time", "cap.q", "v"].map(String::from).to_vec();
        let (table, _) = run_octave(&file, &dir, "tstop = 0.1;", &header, "element");
        check("the MATLAB driver", last_v(&table), reference(0.1), 2e-5);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A body (300 kg) on a spring (2e4 N/m) and damper (1500 N s/m) over a road that rises
/// 5 cm between t = 1 and 1.1 (`der(interp(bump, time))`, a flow source of the table's
/// slopes), with output times 0.5 apart: the corner at t = 1 is a communication point.
/// The FMU's co-simulation and the MATLAB driver went on from there with the solver's
/// history from before it, whose first implicit step, judged at its end (t = 1.1, where
/// the road is still again), never saw the road move: both gave 0 at t = 1.5. Each
/// export against RK4 of the same equations (10⁵ steps a second; 10⁶ differ from them
/// by 7e-6 of the spring's largest stretch, RK4 being first order across the road's
/// jumps in speed): 1e-3 of that stretch (0.035 m), at the default rtol.
#[test]
fn exports_start_afresh_at_a_tables_corner() {
    if !have("cc", &["--version"]) {
        return;
    }
    let dir = scratch("corner");
    let file = model_in(
        &dir,
        "bump.bgl",
        "model Bump
  table bump = [0, 0; 1, 0; 1.1, 0.05; 5, 0.05];
  Sf road(f = der(interp(bump, time)));
  0 force; 1 rel; 1 top;
  C spring(C = 1/2e4); R damper(R = 1500); I body(I = 300);
  bond road -> force; bond force -> top; bond force -> rel;
  bond rel -> spring; bond rel -> damper; bond top -> body;
  experiment(stop = 1.5, interval = 0.5);
end Bump;
",
    );
    // The spring's stretch q = road − body and the body's momentum p:
    // q' = road' − p/m, p' = k·q + c·q'.
    let (k, c, m) = (2e4, 1500.0, 300.0);
    let road = |t: f64| if (1.0..1.1).contains(&t) { 0.5 } else { 0.0 };
    let rate = |t: f64, q: f64, p: f64| {
        let dq = road(t) - p / m;
        (dq, k * q + c * dq)
    };
    let (mut q, mut p, h) = (0.0, 0.0, 1e-5);
    for i in 0..150_000 {
        let t = i as f64 * h;
        let (a1, b1) = rate(t, q, p);
        let (a2, b2) = rate(t + h / 2.0, q + h / 2.0 * a1, p + h / 2.0 * b1);
        let (a3, b3) = rate(t + h / 2.0, q + h / 2.0 * a2, p + h / 2.0 * b2);
        let (a4, b4) = rate(t + h, q + h * a3, p + h * b3);
        q += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        p += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    }
    let bound = 1e-3 * 0.035;
    let check = |what: &str, got: f64| {
        assert!(
            (got - q).abs() <= bound,
            "{what}: spring.q = {got}, RK4 {q}"
        );
    };
    let last_q = |table: &Table| {
        let j = table
            .header
            .iter()
            .position(|h| h == "spring.q")
            .expect("q");
        table.rows.last().expect("rows")[j]
    };
    let (table, _) = run_c(&file, &dir, &[]);
    check("the C driver", last_q(&table));
    if let Some(python) = python_with("fmpy") {
        let columns = ["time".to_string(), "spring.q".to_string()];
        for kind in [&["--cs"][..], &[]] {
            let table = run_fmu(&python, &file, &dir, &columns, kind);
            check(&format!("the FMU {kind:?}"), last_q(&table));
        }
    }
    if have("octave-cli", &["--version"]) {
        let header: Vec<String> = ["time", "spring.q", "body.p"].map(String::from).to_vec();
        let (table, _) = run_octave(&file, &dir, "", &header, "element");
        check("the MATLAB driver", last_q(&table));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A pulse of flow into a tank, 0.01 s long, that begins between two output times and
/// `delay` after 5.5 s: the tank ends holding its area, 0.01. The C driver once stepped
/// straight over it (its Runge–Kutta steps had grown to the output interval over the
/// still input) and wrote 0 at the end without a word; every driver now ends a step at
/// each corner of a table read in time, where the parameters as set put it (the FMU's
/// corners, and the MATLAB driver's, were those of the export's parameter values: both
/// missed the pulse when `delay` was set). The drivers' rtol is 1e-6 of
/// the 0.01 held: 1e-7 bounds their error with tenfold room.
#[test]
fn exports_meet_a_pulse_shorter_than_their_steps_where_the_parameters_put_it() {
    if !have("cc", &["--version"]) {
        return;
    }
    let dir = scratch("pulse");
    let file = model_in(
        &dir,
        "pulse.bgl",
        "model Pulse
  parameter Real delay = 0;
  table pulse = [0, 0; 5.5, 0; 5.5, 1; 5.51, 1; 5.51, 0; 30, 0];
  Sf feed(f = interp(pulse, time - delay));
  C tank(C = 1);
  bond feed -> tank;
  experiment(stop = 20, interval = 1);
end Pulse;
",
    );
    let held = |table: &Table, at: f64| {
        let j = table.header.iter().position(|h| h == "tank.q").expect("q");
        let row = table
            .rows
            .iter()
            .find(|r| (r[0] - at).abs() < 1e-9)
            .expect("the time");
        row[j]
    };
    let check = |what: &str, table: &Table, delay: f64| {
        let before = held(table, (5.5 + delay).floor());
        let after = held(table, (5.5 + delay).ceil());
        assert!(before.abs() < 1e-7, "{what}: {before} before the pulse");
        assert!((after - 0.01).abs() < 1e-7, "{what}: {after} after it");
        assert!(
            (held(table, 20.0) - 0.01).abs() < 1e-7,
            "{what}: at the end"
        );
    };
    for delay in [0.0, 3.0] {
        let set = format!("delay={delay}");
        let (table, _) = run_c(&file, &dir, &[&set]);
        check(&format!("the C driver, {set}"), &table, delay);
        if let Some(python) = python_with("fmpy") {
            let columns = ["time".to_string(), "tank.q".to_string()];
            for kind in [&["--cs"][..], &[]] {
                let args: Vec<&str> = kind.iter().copied().chain([set.as_str()]).collect();
                let table = run_fmu(&python, &file, &dir, &columns, &args);
                check(&format!("the FMU {kind:?}, {set}"), &table, delay);
            }
        }
        if have("octave-cli", &["--version"]) {
            let header: Vec<String> = ["time", "tank.q"].map(String::from).to_vec();
            let setup = format!("p = Pulse_parameters(struct('delay', {delay}));");
            let (table, _) = run_octave(&file, &dir, &setup, &header, "element");
            check(&format!("the MATLAB driver, {set}"), &table, delay);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
