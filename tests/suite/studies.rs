//! Design studies: limits (`assert`) over a run, checked against closed forms.

use crate::common::{self, bgl, stderr, stdout};
use bgl::diagnostics::code;
use bgl::pipeline::SimulationOptions;

/// A unit mass on a spring of stiffness k, pushed by a unit force from rest: the stretch
/// is q(t) = (1 - cos ωt)/k with ω = √k, the velocity f(t) = sin(ωt)/ω.
const PUSHED_SPRING: &str = r#"
model Pushed "a unit force on a mass and a spring"
  parameter Real k = 100;
  Se force(e = 1);
  I mass(I = 1);
  C spring(C = 1/k);
  1 j;
  bond force -> j; bond j -> mass; bond j -> spring;
  assert spring.q < 0.015 "stretch limit [m]";
  assert mass.f > -1 and mass.f < 1;
  experiment(stop = 1, interval = 0.001);
end Pushed;
"#;

/// The stretch limit first fails where (1 - cos 10t)/100 = 0.015, t = acos(-1/2)/10,
/// found by root finding to the solver's tolerance (1e-10 relative: 1e-7 in time is
/// loose for it); its worst margin is 0.015 - 2/k at t = π/10, seen at the output times
/// (the nearest, 0.314, is 1.6e-4 from π/10: the margin there is 1.3e-8 off the extreme,
/// (ωδ)²/2k). The speed limit holds,
/// its least margin 1 - 1/ω at ωt = π/2.
#[test]
fn a_limit_fails_where_the_closed_form_says_and_reports_its_worst_margin() {
    let a = common::analyse_text("pushed.bgl", PUSHED_SPRING);
    let run = common::simulate(&a, &common::tight());
    let [stretch, speed] = &run.limits[..] else {
        panic!("two limits: {:?}", run.limits)
    };
    let failed = stretch.failed.expect("the stretch limit fails");
    let exact = (-0.5f64).acos() / 10.0;
    assert!((failed - exact).abs() < 1e-7, "{failed} against {exact}");
    assert!(
        (stretch.worst - (0.015 - 0.02)).abs() < 2e-8,
        "{}",
        stretch.worst
    );
    assert!((stretch.worst_time - std::f64::consts::PI / 10.0).abs() < 1e-3);
    assert_eq!(stretch.condition, "spring.q < 0.015");
    assert_eq!(stretch.message.as_deref(), Some("stretch limit [m]"));
    assert_eq!(speed.failed, None);
    // At t = π/20, 8e-5 from the output 0.157: 3.2e-8 off, (ωδ)²/2ω.
    assert!((speed.worst - 0.9).abs() < 1e-7, "{}", speed.worst);
    // One warning, with the code for a failed limit.
    let codes: Vec<String> = run.warnings.iter().map(|w| w.code.to_string()).collect();
    assert_eq!(codes, ["W0506"], "{codes:?}");
}

/// With `stop_on_limit` the run ends where the limit first fails: its last row is there.
#[test]
fn stop_on_limit_ends_the_run_where_a_limit_fails() {
    let a = common::analyse_text("pushed.bgl", PUSHED_SPRING);
    let options = SimulationOptions {
        stop_on_limit: true,
        ..common::tight()
    };
    let run = common::simulate(&a, &options);
    let last = *run.times.last().expect("rows");
    let exact = (-0.5f64).acos() / 10.0;
    assert!((last - exact).abs() < 1e-7, "{last} against {exact}");
    assert_eq!(run.stopped, Some(last));
    let q = run.column("spring.q").expect("the stretch");
    assert!((q[q.len() - 1] - 0.015).abs() < 1e-9, "{}", q[q.len() - 1]);
}

/// A component's limit is the instance's: its names are prefixed like the rest.
#[test]
fn a_components_limit_holds_for_each_instance() {
    let text = r#"
component Spring "a spring with a working limit"
  parameter Real k = 100;
  parameter Real most = 1;
  port a;
  C c(C = 1/k);
  bond a -> c;
  assert c.e < most "working limit [N]";
end Spring;

model Two
  Se force(e = 1);
  I mass(I = 1);
  Spring soft(k = 100, most = 1.5), hard(k = 400, most = 1.5);
  1 j;
  bond force -> j; bond j -> mass; bond j -> soft.a; bond j -> hard.a;
  experiment(stop = 1);
end Two;
"#;
    // On one 1-junction the springs share the stretch q = (1 - cos ωt)/500, ω = √500:
    // the soft one's force 100q stays under 0.4, the hard one's 400q reaches 1.6 and
    // passes 1.5 where cos ωt = -7/8.
    let a = common::analyse_text("two.bgl", text);
    let run = common::simulate(&a, &common::tight());
    let names: Vec<&str> = run.limits.iter().map(|l| l.condition.as_str()).collect();
    assert_eq!(names, ["soft.c.e < 1.5", "hard.c.e < 1.5"], "{names:?}");
    assert_eq!(run.limits[0].failed, None, "{:?}", run.limits);
    let failed = run.limits[1].failed.expect("the hard spring's limit fails");
    let exact = (-0.875f64).acos() / 500f64.sqrt();
    assert!((failed - exact).abs() < 1e-7, "{failed} against {exact}");
}

/// A scratch folder for one test, with the pushed spring's model in it.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("bgl-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a folder");
    std::fs::write(dir.join("pushed.bgl"), PUSHED_SPRING).expect("the model");
    dir
}

fn csv_rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

/// Sweeping the stiffness: the greatest stretch is 2/k (the closed form, to the solver's
/// 1e-6 relative tolerance and the 1 ms output grid: 1e-4 relative is loose), and the
/// stretch limit fails exactly where 2/k > 0.015, k < 133.3. A summary asked for twice is
/// one column, as `--vars` gives a column once.
#[test]
fn a_sweep_of_the_stiffness_matches_the_closed_form_and_the_limit() {
    let dir = scratch("stiffness");
    let model = dir.join("pushed.bgl").display().to_string();
    let o = bgl(&[
        "sweep",
        &model,
        "--set",
        "k=100:200:5",
        "--summary",
        "max:spring.q",
        "--summary",
        "max:spring.q",
    ]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_rows(&stdout(&o));
    assert_eq!(
        rows[0],
        [
            "k",
            "max:spring.q",
            "limit:spring.q < 0.015",
            "limit:mass.f > -1 and mass.f < 1",
            "status"
        ]
    );
    assert_eq!(rows.len(), 6, "{rows:?}");
    for row in &rows[1..] {
        let k: f64 = row[0].parse().expect("k");
        let q: f64 = row[1].parse().expect("max q");
        assert!((q - 2.0 / k).abs() < 1e-4 * 2.0 / k, "k = {k}: {q}");
        let fails = 2.0 / k > 0.015;
        assert_eq!(row[2], if fails { "failed" } else { "held" }, "k = {k}");
        assert_eq!(row[3], "held");
        assert_eq!(row[4], "ok");
    }
}

/// Without `--summary`, a model without outputs reports the greatest value of each state
/// (the pushed spring has none): the momentum's is 1/ω = 1/√k and the stretch's 2/k, to
/// the solver's 1e-6 relative tolerance and the 1 ms grid (the peaks fall between output
/// times: (ωδ)²/2 ≤ 1.3e-5 relative, so 1e-4 is loose).
#[test]
fn a_sweep_of_a_model_without_outputs_reports_each_states_greatest_value() {
    let dir = scratch("states");
    let model = dir.join("pushed.bgl").display().to_string();
    let o = bgl(&["sweep", &model, "--set", "k=100,400"]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_rows(&stdout(&o));
    assert_eq!(
        rows[0][..3],
        ["k", "max:mass.p", "max:spring.q"],
        "{:?}",
        rows[0]
    );
    assert_eq!(rows.len(), 3, "{rows:?}");
    for row in &rows[1..] {
        let k: f64 = row[0].parse().expect("k");
        let p: f64 = row[1].parse().expect("max p");
        let q: f64 = row[2].parse().expect("max q");
        let w = k.sqrt();
        assert!((p - 1.0 / w).abs() < 1e-4 / w, "k = {k}: {p}");
        assert!((q - 2.0 / k).abs() < 1e-4 * 2.0 / k, "k = {k}: {q}");
    }
}

/// Each row of a sweep is what `bgl simulate --summary` gives for the same values (to
/// every digit: the same program, run the same way), in the same order whatever the
/// number of threads; the shards of a sweep concatenate to the whole.
#[test]
fn a_sweep_agrees_with_single_runs_in_any_order_of_threads_and_shards() {
    let sweep = |extra: &[&str]| {
        let mut args = vec![
            "sweep",
            "examples/arresting_gear.bgl",
            "--set",
            "M=150,220",
            "--set",
            "v0=200:300:3",
            "--summary",
            "max:E9,final:Q1",
        ];
        args.extend_from_slice(extra);
        let o = bgl(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        stdout(&o)
    };
    let (one, two) = (sweep(&["--jobs", "1"]), sweep(&["--jobs", "2"]));
    assert_eq!(one, two);
    let shards: String = (1..=4)
        .map(|i| sweep(&["--shard", &format!("{i}/4")]))
        .collect();
    assert_eq!(shards, one);
    let rows = csv_rows(&one);
    assert_eq!(rows.len(), 7);
    for row in &rows[1..] {
        let o = bgl(&[
            "simulate",
            "examples/arresting_gear.bgl",
            "--set",
            &format!("M={}", row[0]),
            "--set",
            &format!("v0={}", row[1]),
            "--vars",
            "E9,Q1",
            "--summary",
            "--format",
            "json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
        let e9 = v["columns"]["E9"]["max"].as_f64().expect("max E9");
        let q1 = v["columns"]["Q1"]["final"].as_f64().expect("final Q1");
        assert_eq!(row[2], bgl::report::format_value(e9), "{row:?}");
        assert_eq!(row[3], bgl::report::format_value(q1), "{row:?}");
        let held: Vec<bool> = v["limits"]
            .as_array()
            .expect("limits")
            .iter()
            .map(|l| l["held"].as_bool().expect("held"))
            .collect();
        let swept: Vec<bool> = row[4..8].iter().map(|c| c == "held").collect();
        assert_eq!(swept, held, "{row:?}");
    }
}

/// A run that fails says why in its row and the others go on; JSON has the same runs.
#[test]
fn a_failing_run_says_why_and_the_sweep_goes_on() {
    let dir = scratch("failing");
    let model = dir.join("pushed.bgl");
    let text = PUSHED_SPRING.replace(
        "experiment(stop = 1, interval = 0.001);",
        "parameter Real T = 1;\n  experiment(stop = T);",
    );
    std::fs::write(&model, text).expect("the model");
    let model = model.display().to_string();
    let o = bgl(&["sweep", &model, "--set", "T=1,-1,2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 4, "{out}");
    assert!(
        lines[1].ends_with(",ok") && lines[3].ends_with(",ok"),
        "{out}"
    );
    assert!(
        lines[2].starts_with("-1,,") && lines[2].contains("stop"),
        "{out}"
    );
    // As many cells as the header, the reason last.
    assert_eq!(
        lines[2].split(',').count(),
        lines[0].split(',').count(),
        "{out}"
    );
    let json = dir.join("runs.json");
    let o = bgl(&[
        "sweep",
        &model,
        "--set",
        "T=1,-1,2",
        "-o",
        &json.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let runs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("the JSON")).expect("JSON");
    let _ = std::fs::remove_dir_all(&dir);
    let runs = runs.as_array().expect("an array");
    assert_eq!(runs.len(), 3);
    assert!(runs[0]["error"].is_null() && runs[1]["error"].is_string());
    assert_eq!(runs[2]["parameters"]["T"], 2.0);
    assert_eq!(runs[2]["limits"][0]["held"], false);
}

/// Bad sweeps are usage errors that say what to write, and write nothing.
#[test]
fn bad_sweeps_are_usage_errors_and_write_nothing() {
    let dir = scratch("bad");
    let model = dir.join("pushed.bgl").display().to_string();
    let out = dir.join("runs.csv").display().to_string();
    for (args, says) in [
        (vec!["--set", "kk=1,2"], "did you mean `k`?"),
        (vec!["--set", "k=1:2:0"], "has no points"),
        (vec!["--set", "k=1:x:3"], "is not a number"),
        (vec!["--set", "k"], "NAME=VALUES"),
        (vec!["--set", "=1,2"], "NAME=VALUES"),
        (
            vec!["--set", "k=1,2", "--summary", "top:spring.q"],
            "not a statistic",
        ),
        (
            vec!["--set", "k=1,2", "--summary", "max:spring.x"],
            "did you mean `spring.q`?",
        ),
        (vec!["--set", "k=1,2", "--shard", "3/2"], "1 ≤ I ≤ N"),
        (
            vec!["--set", "k=1,2", "--plot", "e.svg"],
            "two swept parameters",
        ),
        (vec!["--set", "k=1,2", "--set", "k=3"], "swept twice"),
    ] {
        let mut all = vec!["sweep", model.as_str(), "-o", out.as_str()];
        all.extend(args.iter().copied());
        let o = bgl(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(
            !std::path::Path::new(&out).exists(),
            "{args:?} wrote a file"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The seed's design question as a picture: the envelope over weight and speed is SVG
/// with its axes named in their units, a point per run and the limits in the legend; it
/// is the README's figure (looked at when committed: regenerate it with the README's
/// command).
#[test]
fn the_envelope_over_two_parameters_is_drawn() {
    let dir = scratch("envelope");
    let svg = dir.join("envelope.svg");
    let o = bgl(&[
        "sweep",
        "examples/arresting_gear.bgl",
        "--set",
        "M=120:240:7",
        "--set",
        "v0=150:300:7",
        "-o",
        &dir.join("runs.csv").display().to_string(),
        "--plot",
        &svg.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&svg).expect("the envelope");
    let _ = std::fs::remove_dir_all(&dir);
    let committed =
        std::fs::read_to_string(crate::common::root().join("docs/figures/envelope.svg"));
    assert!(
        committed.ok().as_deref() == Some(text.as_str()),
        "regenerate docs/figures/envelope.svg with the README's command"
    );
    let doc = roxmltree::Document::parse(&text).expect("well-formed SVG");
    let labels = crate::common::svg_texts(&text);
    for wanted in [
        "M [slug]",
        "v0 [ft/s]",
        "every limit held",
        "E9 < 45000 failed",
    ] {
        assert!(
            labels.iter().any(|l| l == wanted),
            "no `{wanted}` in {labels:?}"
        );
    }
    let points = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .count();
    // The 49 runs and the legend's markers.
    assert!(points >= 49, "{points} circles");
}

/// Random stiffness k ~ uniform(100, 200): the greatest stretch 2/k has its p-quantile
/// at 2/(200 - 100p), and the stretch limit (2/k < 0.015) holds with probability 2/3.
/// With 1500 runs a quantile's standard error is about 0.9 % of it and the fraction's
/// 0.012: the tolerances are four of them. The same seed draws the same runs whatever
/// the threads and the shards; another seed draws others.
#[test]
fn random_runs_have_the_distribution_their_laws_give() {
    let dir = scratch("random");
    let model = dir.join("pushed.bgl").display().to_string();
    let out = dir.join("runs.csv").display().to_string();
    let run = |seed: &str, extra: &[&str]| {
        let mut args = vec![
            "sweep",
            &model,
            "--sample",
            "k=uniform(100,200)",
            "--runs",
            "1500",
            "--seed",
            seed,
            "--interval",
            "0.005",
            "--summary",
            "max:spring.q",
            "-o",
            &out,
        ];
        args.extend_from_slice(extra);
        let o = bgl(&args);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        (stdout(&o), std::fs::read_to_string(&out).expect("the runs"))
    };
    let (table, runs) = run("11", &["--jobs", "2"]);
    let line = table
        .lines()
        .find(|l| l.starts_with("max:spring.q"))
        .unwrap_or_else(|| panic!("{table}"));
    let cells: Vec<f64> = line
        .split_whitespace()
        .skip(1)
        .map(|c| c.parse().expect("a number"))
        .collect();
    let [count, _mean, _sd, p5, p50, p95] = cells[..] else {
        panic!("{line}")
    };
    assert_eq!(count, 1500.0);
    for (got, p) in [(p5, 0.05), (p50, 0.5), (p95, 0.95)] {
        let exact = 2.0 / (200.0 - 100.0 * p);
        assert!(
            (got - exact).abs() < 0.036 * exact,
            "p{p}: {got} against {exact}"
        );
    }
    let held = table
        .lines()
        .find(|l| l.starts_with("spring.q < 0.015"))
        .and_then(|l| l.split_whitespace().last())
        .and_then(|c| c.trim_end_matches('%').parse::<f64>().ok())
        .unwrap_or_else(|| panic!("{table}"));
    assert!((held / 100.0 - 2.0 / 3.0).abs() < 0.048, "held in {held} %");
    // Each run's draw is its own: one thread, or three shards, give the same rows.
    assert_eq!(run("11", &["--jobs", "1"]).1, runs);
    let shards: String = (1..=3)
        .map(|i| run("11", &["--shard", &format!("{i}/3")]).1)
        .collect();
    assert_eq!(shards, runs);
    let (_, other) = run("12", &[]);
    assert_ne!(other, runs);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Random runs' mistakes are usage errors.
#[test]
fn bad_random_runs_are_usage_errors() {
    let dir = scratch("bad-random");
    let model = dir.join("pushed.bgl").display().to_string();
    for (args, says) in [
        (
            vec!["--sample", "k=gauss(1,2)", "--runs", "5"],
            "not a distribution",
        ),
        (
            vec!["--sample", "k=normal(1,-2)", "--runs", "5"],
            "must be positive",
        ),
        (vec!["--sample", "k=normal(100,2)"], "give --runs"),
        (
            vec!["--set", "k=1,2", "--runs", "5"],
            "--runs counts random runs",
        ),
        (
            vec![
                "--set",
                "k=1,2",
                "--sample",
                "T=uniform(1,2)",
                "--runs",
                "5",
            ],
            "is not a parameter",
        ),
        (
            vec!["--sample", "k=uniform(1,2)", "--set", "k=3", "--runs", "5"],
            "swept twice",
        ),
        (
            vec!["--sample", "k=uniform(1,2)", "--runs", "0"],
            "--runs is from 1",
        ),
        (
            vec!["--sample", "k=uniform(1,2)", "--runs", "2000000"],
            "split the runs with --shard",
        ),
        (
            vec!["--sample", "k=uniform(1,2)", "--runs", "20000000"],
            "--runs is from 1",
        ),
        (
            vec![
                "--sample",
                "k=uniform(1,2)",
                "--runs",
                "5",
                "--jobs",
                "100000",
            ],
            "--jobs is at most",
        ),
    ] {
        let mut all = vec!["sweep", model.as_str()];
        all.extend(args.iter().copied());
        let o = bgl(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A table read past its last point is a warning from the time it leaves (t = 2 here,
/// where the profile ends, found by root finding), saying how far beyond the run read it
/// (1, at the stop time 3); a run that stays within gives none.
#[test]
fn a_table_read_outside_its_points_is_a_warning() {
    let text = r#"
model Road "a road profile shorter than the run"
  table profile = [0, 0; 1, 0.1; 2, 0];
  Sf road(f = interp(profile, time));
  C spring(C = 0.01);
  bond road -> spring;
  experiment(stop = 3);
end Road;
"#;
    let a = common::analyse_text("road.bgl", text);
    let run = common::simulate(&a, &common::tight());
    let said: Vec<&str> = run.warnings.iter().map(|w| w.message.as_str()).collect();
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0].starts_with("table `profile` (points 0 … 2) is not kept: from t = 2 "),
        "{}",
        said[0]
    );
    assert!(said[0].contains("up to 1 beyond"), "{}", said[0]);
    assert!(
        run.limits.is_empty(),
        "the checks are not the model's limits"
    );
    let within = SimulationOptions {
        stop: Some(2.0),
        ..common::tight()
    };
    assert!(common::simulate(&a, &within).warnings.is_empty());
}

/// A position source reads its table through the table's slopes
/// (`der(interp(bump, time))`): the table is read, not "never read" (W0216, which it
/// was called), and a run past its end names it as the model does, once for both reads.
#[test]
fn a_table_read_through_its_slopes_is_read_and_named_as_declared() {
    let text = r#"
model Bump "a spring pushed by a position profile, and that profile recorded"
  table bump = [0, 0; 1, 0; 1.1, 0.05; 2, 0.05];
  Sf road(f = der(interp(bump, time)));
  C spring(C = 1e-4);
  bond road -> spring;
  output Real height = interp(bump, time);
  experiment(stop = 3);
end Bump;
"#;
    let a = common::analyse_text("bump.bgl", text);
    let alone = text.replace("  output Real height = interp(bump, time);\n", "");
    for a in [&a, &common::analyse_text("alone.bgl", &alone)] {
        assert!(
            !a.warnings.iter().any(|w| w.code == code::UNUSED),
            "{:?}",
            a.warnings
        );
    }
    let run = common::simulate(&a, &common::tight());
    let said: Vec<&str> = run.warnings.iter().map(|w| w.message.as_str()).collect();
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0].starts_with("table `bump` (points 0 … 2) is not kept: from t = 2 "),
        "{}",
        said[0]
    );
}

/// A value set on the session sits under the swept ones: sweeping `v0` after setting it
/// gives each run its own speed (the start momentum M/2·v0, the greatest as the aircraft
/// slows, tells which it had).
#[test]
fn swept_values_replace_those_set_on_the_session() {
    let mut session = bgl::Session::new();
    session
        .load_file(&common::root().join("examples/arresting_gear.bgl"))
        .expect("the model");
    session.set("v0", 200.0).expect("v0 is a parameter");
    let sets = ["v0=150,300".to_string()];
    let summaries = ["max:plane.p".to_string()];
    let spec = bgl::study::Spec {
        sets: &sets,
        summaries: &summaries,
        ..bgl::study::Spec::default()
    };
    let plan = session.sweep_plan(&spec).expect("a plan");
    let options = SimulationOptions {
        stop: Some(0.1),
        ..SimulationOptions::default()
    };
    let mut momenta = Vec::new();
    session
        .sweep(&plan, &options, 2, &mut |row| {
            momenta.push(row.outcome.expect("a run").values[0]);
            true
        })
        .expect("the sweep");
    // M = 184 slug: half the aircraft's momentum at each swept speed.
    assert_eq!(momenta, vec![92.0 * 150.0, 92.0 * 300.0]);
}
