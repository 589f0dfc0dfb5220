//! Forward sensitivities, checked against closed forms and against central differences of
//! the runs themselves (a second method: the runs do not use the sensitivity equations).

use crate::common::{self, bgl, stderr, stdout};
use bgl::pipeline::SimulationOptions;
use bgl::Session;

fn session(path: &str) -> Session {
    let mut s = Session::new();
    s.load_file(&common::root().join(path))
        .expect("the model loads");
    s
}

fn tight() -> SimulationOptions {
    SimulationOptions {
        rtol: Some(1e-10),
        ..SimulationOptions::default()
    }
}

/// Central differences of whole runs, `(x(p + h) − x(p − h)) / 2h` at every row and
/// column, with `h` = 1e-4 of the parameter.
fn central_differences(s: &mut Session, name: &str, value: f64) -> Vec<Vec<f64>> {
    let h = 1e-4 * value.abs();
    let mut run = |v: f64| {
        s.set(name, v).expect("a parameter");
        s.simulate(&tight()).expect("the run").rows
    };
    let (up, down) = (run(value + h), run(value - h));
    s.set(name, value).expect("a parameter");
    up.iter()
        .zip(&down)
        .map(|(u, d)| u.iter().zip(d).map(|(u, d)| (u - d) / (2.0 * h)).collect())
        .collect()
}

/// Every state and output of the mass-spring-damper, by each of its four parameters, at
/// every output time. A difference quotient with h = 1e-4·p errs by about (h/p)² = 1e-8
/// of the derivative (truncation), and by the runs' error over 2h: rtol 1e-10 of x over
/// 2e-4 of p, about 1e-6 of x/p; the bound, 1e-5 of each sensitivity's largest magnitude,
/// leaves room for both. The force enters linearly, so x/F is its sensitivity exactly.
#[test]
fn sensitivities_of_a_mass_spring_damper_equal_central_differences_of_its_runs() {
    let mut s = session("examples/mass_spring_damper.bgl");
    let sens = s
        .sensitivities(&tight(), &["k", "b", "m", "F"])
        .expect("sensitivities");
    let names = sens.trajectory.names.clone();
    assert_eq!(names, ["mass.p", "spring.q"]);
    for (k, (name, value)) in sens.parameters.clone().iter().enumerate() {
        let fd = central_differences(&mut s, name, *value);
        assert_eq!(fd.len(), sens.by[k].len());
        for c in 0..names.len() {
            let largest = sens.by[k].iter().map(|r| r[c].abs()).fold(0.0, f64::max);
            let worst = sens.by[k]
                .iter()
                .zip(&fd)
                .map(|(a, b)| (a[c] - b[c]).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= 1e-5 * largest,
                "d({})/d({name}): {worst} off, largest {largest}",
                names[c]
            );
        }
    }
    let force = sens
        .parameters
        .iter()
        .position(|(n, _)| n == "F")
        .expect("F");
    for (row, by) in sens.trajectory.rows.iter().zip(&sens.by[force]) {
        for c in 0..names.len() {
            assert!((by[c] - row[c] / 10.0).abs() <= 1e-9, "{by:?} {row:?}");
        }
    }
}

/// A mass coasting at v0 meets a brake of force F0 where it passes L, at τ = L/v0: the
/// event's time moves with L and v0, and the right-hand side jumps there, so the
/// sensitivities jump too. After τ, x = L + v0·s − F0·s²/2m with s = t − τ, hence
/// ∂x/∂L = F0·s/(m·v0), ∂x/∂v0 = t − F0·L·s/(m·v0²), ∂x/∂m = F0·s²/2m², and for the
/// momentum p = m·v0 − F0·s: ∂p/∂L = F0/v0, ∂p/∂v0 = m(1 − F0·L/(m·v0²)), ∂p/∂m = v0.
/// Without the jump ∂x/∂L would stay 0. Bound: 1e-8, the event's location error (the
/// root is found to about rtol 1e-10 in time) times rates of order 1.
#[test]
fn sensitivities_jump_where_an_event_moves_with_the_parameter() {
    let mut s = Session::new();
    s.load_text("brake.bgl", BRAKE).expect("the model");
    let sens = s
        .sensitivities(&tight(), &["L", "v0", "m"])
        .expect("sensitivities");
    let (m, l, f0, v0) = (2.0, 1.0, 3.0, 2.0);
    let tau = l / v0;
    let names = &sens.trajectory.names;
    let q = names.iter().position(|n| n == "track.q").expect("track.q");
    let p = names.iter().position(|n| n == "mass.p").expect("mass.p");
    let mut checked = 0;
    for (r, &t) in sens.trajectory.times.iter().enumerate() {
        let after = (t - tau).max(0.0);
        let crossed = if t > tau { 1.0 } else { 0.0 };
        let expected = [
            (0, q, f0 * after / (m * v0)),
            (0, p, crossed * f0 / v0),
            (1, q, t - f0 * l * after / (m * v0 * v0)),
            (1, p, m * (1.0 - crossed * f0 * l / (m * v0 * v0))),
            (2, q, f0 * after * after / (2.0 * m * m)),
            (2, p, v0),
        ];
        if (t - tau).abs() < 1e-6 {
            continue; // on the event itself either side is right
        }
        for (k, c, want) in expected {
            let got = sens.by[k][r][c];
            assert!(
                (got - want).abs() < 1e-8,
                "d({})/d({}) at t = {t}: {got} against {want}",
                names[c],
                sens.parameters[k].0
            );
            checked += 1;
        }
    }
    assert!(checked > 800, "{checked}");
}

/// A DAE: a diode, in series with a resistor, charging a capacitor from a sine source
/// (the diode's current is an algebraic variable, solved by IDA). The sensitivities of
/// the capacitor's final charge and of the peak current to the resistance, the
/// capacitance and the amplitude, against central differences of runs (h = 1e-4 of the
/// parameter) at rtol 1e-10. Bound: 2e-4 relative, the differences' error (the peak's
/// grid and the runs' tolerance over 2h).
#[test]
fn sensitivities_of_a_dae_equal_central_differences_of_its_runs() {
    let mut s = Session::new();
    s.load_text("rectifier.bgl", RECTIFIER).expect("the model");
    let sens = s
        .sensitivities(&tight(), &["R", "Cap", "U"])
        .expect("sensitivities");
    assert!(
        sens.trajectory.solver.starts_with("IDA"),
        "{}",
        sens.trajectory.solver
    );
    let columns = s.columns().expect("columns");
    let wanted: Vec<_> = ["final:c.q", "max:current"]
        .iter()
        .map(|w| bgl::study::wanted(w, &columns).expect("a summary"))
        .collect();
    for (k, (name, value)) in sens.parameters.clone().iter().enumerate() {
        let fd = central_differences(&mut s, name, *value);
        let rows = &sens.trajectory.rows;
        for w in &wanted {
            let (_, by) = sens.summary(w).expect("a summary");
            let at = match w.statistic {
                bgl::study::Statistic::Max => (0..rows.len())
                    .max_by(|&a, &b| rows[a][w.column].total_cmp(&rows[b][w.column]))
                    .expect("rows"),
                _ => rows.len() - 1,
            };
            let difference = fd[at][w.column];
            assert!(
                (by[k] - difference).abs() <= 2e-4 * difference.abs(),
                "d({})/d({name}): {} against {difference}",
                w.label,
                by[k]
            );
        }
    }
}

const RECTIFIER: &str = r#"
model Rectifier "a diode charging a capacitor through a resistor"
  parameter Real U = 5;
  parameter Real R = 100;
  parameter Real Cap = 1e-4;
  Se s(e = U*sin(2*3.141592653589793*50*time));
  R r(R = R);
  R d(f = 1e-12*(exp(e/0.025) - 1));
  C c(C = Cap);
  1 j;
  bond s -> j; bond j -> r; bond j -> d; bond j -> c;
  output Real current = d.f;
  experiment(stop = 0.04, interval = 1e-4);
end Rectifier;
"#;

const BRAKE: &str = r#"
model Brake "a mass coasting into a brake"
  parameter Real m = 2;
  parameter Real L = 1;
  parameter Real F0 = 3;
  parameter Real v0 = 2;
  I mass(I = m, p0 = m*v0);
  C track(e = 0);
  Se brake(e = if track.q > L then -F0 else 0);
  1 v;
  bond brake -> v;
  bond v -> mass;
  bond v -> track;
  experiment(stop = 1.5, interval = 0.01);
end Brake;
"#;

/// The arresting gear (tables, cables that go slack, events): the sensitivities of the
/// seed's design summaries to the pendant's stiffness, the aircraft's mass and speed,
/// against central differences of runs at rtol 1e-10. The greatest value's derivative is
/// the sensitivity where it is reached (the envelope theorem), so both sides see the same
/// output grid. Bound: 1e-4 relative, for differences of maxima over a grid of 0.005 s.
#[test]
fn the_arresting_gears_design_summaries_have_the_sensitivities_of_its_runs() {
    let mut s = session("examples/arresting_gear.bgl");
    let sens = s
        .sensitivities(&tight(), &["K1", "M", "v0"])
        .expect("sensitivities");
    let columns = s.columns().expect("columns");
    let wanted: Vec<_> = ["max:E4", "max:Q11", "final:Q1"]
        .iter()
        .map(|w| bgl::study::wanted(w, &columns).expect("a summary"))
        .collect();
    for (k, (name, value)) in sens.parameters.clone().iter().enumerate() {
        let h = 1e-4 * value;
        let mut summary = |v: f64| -> Vec<f64> {
            s.set(name, v).expect("a parameter");
            let run = s.simulate(&tight()).expect("a run");
            let values = wanted
                .iter()
                .map(|w| {
                    let mut column = run.rows.iter().map(|r| r[w.column]);
                    match w.statistic {
                        bgl::study::Statistic::Max => column.fold(f64::MIN, f64::max),
                        _ => column.next_back().expect("rows"),
                    }
                })
                .collect();
            s.set(name, *value).expect("a parameter");
            values
        };
        let (up, down) = (summary(value + h), summary(value - h));
        for (i, w) in wanted.iter().enumerate() {
            let (_, by) = sens.summary(w).expect("a summary");
            let fd = (up[i] - down[i]) / (2.0 * h);
            assert!(
                (by[k] - fd).abs() <= 1e-4 * fd.abs(),
                "d({})/d({name}): {} against {fd}",
                w.label,
                by[k]
            );
        }
    }
}

/// The command line: the CSV's columns, the table of summaries (the force's relative
/// sensitivity is 1: the response is linear in it), and bad input.
#[test]
fn the_sensitivity_command_writes_columns_and_a_table_and_refuses_bad_input() {
    let o = bgl(&[
        "sensitivity",
        "examples/mass_spring_damper.bgl",
        "--params",
        "k,F",
        "--vars",
        "spring.q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert_eq!(
        out.lines().next(),
        Some("time,d(spring.q)/d(k),d(spring.q)/d(F)")
    );
    assert_eq!(out.lines().count(), 502);
    let o = bgl(&[
        "sensitivity",
        "examples/mass_spring_damper.bgl",
        "--params",
        "F",
        "--of",
        "final:spring.q",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    let relative = json[0]["sensitivities"][0]["relative"]
        .as_f64()
        .expect("a number");
    assert!((relative - 1.0).abs() < 1e-6, "{relative}");

    let dir = std::env::temp_dir().join(format!("bgl-sensitivity-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let csv = dir.join("s.csv");
    let csv = csv.to_str().expect("a path");
    for (args, exit, says) in [
        (vec!["--params", "kk"], 2, "did you mean `k`?"),
        (vec!["--params", "k,F,k"], 2, "`k` is named twice"),
        (
            vec!["--params", "k", "--of", "t_max:spring.q"],
            2,
            "no sensitivity",
        ),
        (
            vec!["--params", "k", "--of", "max:springq"],
            2,
            "did you mean `spring.q`?",
        ),
    ] {
        let mut all = vec!["sensitivity", "examples/mass_spring_damper.bgl", "-o", csv];
        all.extend(args);
        let o = bgl(&all);
        assert_eq!(o.status.code(), Some(exit), "{all:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{all:?}: {}", stderr(&o));
        assert!(!std::path::Path::new(csv).exists(), "{all:?} wrote a file");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Measurements of the mass-spring-damper's stretch at k = 200, b = 4, every 0.02 s, with
/// Gaussian noise of 1 mm drawn from `seed`, as CSV.
fn noisy_stretch(seed: u64) -> String {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let s = session("examples/mass_spring_damper.bgl");
    let options = SimulationOptions {
        interval: Some(0.02),
        ..tight()
    };
    let run = s.simulate(&options).expect("the run");
    let q = run
        .names
        .iter()
        .position(|n| n == "spring.q")
        .expect("spring.q");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 1e-3).expect("a law");
    let mut csv = String::from("time,spring.q,thermometer\n");
    for (t, row) in run.times.iter().zip(&run.rows) {
        csv += &format!("{t},{},20\n", row[q] + noise.sample(&mut rng));
    }
    csv
}

/// The example's k and b as a fit's unknowns, started at 150 and 2 (the truth is 200, 4).
fn stiffness_and_damping_from_afar() -> [bgl::study::Unknown; 2] {
    let unknown = |name: &str, start: f64| bgl::study::Unknown {
        name: name.to_string(),
        start,
        low: 0.0,
        high: f64::INFINITY,
    };
    [unknown("k", 150.0), unknown("b", 2.0)]
}

/// Least squares on noisy synthetic data from known parameters, started far from them:
/// over 30 noise draws, every estimate is within four of its reported standard errors of
/// the truth, and the estimates scatter as the standard errors say (their spread over
/// the mean standard error between 0.6 and 1.5: with 30 draws a sample deviation is
/// within ±40 % of the true one with near certainty), which an error mis-scaled by a
/// factor of two fails.
#[test]
fn a_fit_recovers_known_parameters_within_their_standard_errors() {
    use bgl::study::Measurements;
    let s = session("examples/mass_spring_damper.bgl");
    let columns = s.columns().expect("columns");
    let unknowns = stiffness_and_damping_from_afar();
    let truth = [200.0, 4.0];
    let mut estimates = vec![Vec::new(); 2];
    let mut errors = vec![Vec::new(); 2];
    for seed in 0..30 {
        let data = Measurements::parse("m.csv", &noisy_stretch(seed), &columns).expect("data");
        assert_eq!(data.ignored, ["thermometer"]);
        let fit = s.fit(&tight(), &data, &unknowns).expect("a fit");
        assert!(fit.fitted.converged, "seed {seed}");
        // Noise far above the tolerance: the standard errors mean what they say.
        assert!(
            fit.warnings
                .iter()
                .all(|w| !w.message.contains("integration's error")),
            "{:?}",
            fit.warnings
        );
        let rms = fit.rms[0].1;
        assert!(
            (rms - 1e-3).abs() < 2e-4,
            "residual {rms} for noise of 1e-3"
        );
        for i in 0..2 {
            let (v, se) = (fit.fitted.values[i], fit.fitted.standard_errors[i]);
            assert!(
                (v - truth[i]).abs() < 4.0 * se,
                "seed {seed}: {} = {v} ± {se}",
                unknowns[i].name
            );
            estimates[i].push(v);
            errors[i].push(se);
        }
    }
    for i in 0..2 {
        let n = estimates[i].len() as f64;
        let mean = estimates[i].iter().sum::<f64>() / n;
        let spread =
            (estimates[i].iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let se = errors[i].iter().sum::<f64>() / n;
        assert!(
            (0.6..1.5).contains(&(spread / se)),
            "{}: estimates spread by {spread}, standard error {se}",
            unknowns[i].name
        );
    }
}

/// Measurements that are a run of the model itself, at the tolerance the fit runs at
/// (the example's 1e-8): the residuals left are mostly the integration's error, and the
/// standard errors computed from them as if they were noise understate how far the values
/// are off (k comes out more than two of them from 200). The fit measures that error
/// against a run at a hundredth of the tolerance and says so (W0903).
#[test]
fn a_fit_to_the_models_own_run_says_its_residuals_are_the_integrations() {
    use bgl::study::Measurements;
    let s = session("examples/mass_spring_damper.bgl");
    let columns = s.columns().expect("columns");
    let options = SimulationOptions {
        interval: Some(0.02),
        ..SimulationOptions::default()
    };
    let run = s.simulate(&options).expect("the run");
    let q = run.names.iter().position(|n| n == "spring.q").expect("q");
    let mut csv = String::from("time,spring.q\n");
    for (t, row) in run.times.iter().zip(&run.rows) {
        csv += &format!("{t},{}\n", row[q]);
    }
    let data = Measurements::parse("m.csv", &csv, &columns).expect("data");
    let unknowns = stiffness_and_damping_from_afar();
    let fit = s
        .fit(&SimulationOptions::default(), &data, &unknowns)
        .expect("a fit");
    let (k, se) = (fit.fitted.values[0], fit.fitted.standard_errors[0]);
    assert!((k - 200.0).abs() > 2.0 * se, "k = {k} ± {se}");
    assert!(
        fit.warnings
            .iter()
            .any(|w| w.code == bgl::diagnostics::code::FIT
                && w.message.contains("integration's own error in `spring.q`")),
        "{:?}",
        fit.warnings
    );
}

/// `bgl fit` as a user runs it, and the measurement files it refuses (each a usage
/// error that writes nothing).
#[test]
fn the_fit_command_reports_the_fitted_values_and_refuses_bad_data() {
    let dir = std::env::temp_dir().join(format!("bgl-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let data = dir.join("measured.csv");
    std::fs::write(&data, noisy_stretch(7)).expect("the data");
    let (data, out) = (data.to_str().expect("a path"), dir.join("fit.csv"));
    let out = out.to_str().expect("a path");
    let model = "examples/mass_spring_damper.bgl";
    let o = bgl(&[
        "fit", model, "--data", data, "--params", "k,b", "--set", "k=150", "--bounds", "k=1:1000",
        "-o", out, "--format", "json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("[W0903]"),
        "the unmatched column is said: {}",
        stderr(&o)
    );
    let json: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    let k = json["parameters"][0]["value"].as_f64().expect("k");
    let se = json["parameters"][0]["standard_error"]
        .as_f64()
        .expect("its error");
    assert!((k - 200.0).abs() < 4.0 * se, "{k} ± {se}");
    let csv = std::fs::read_to_string(out).expect("the fitted run");
    assert_eq!(
        csv.lines().next(),
        Some("time,spring.q,spring.q (measured)")
    );
    assert_eq!(csv.lines().count(), 252);
    std::fs::remove_file(out).expect("removed");

    let bad = dir.join("bad.csv");
    let bad = bad.to_str().expect("a path");
    for (text, args, says) in [
        ("time,springq\n0,1\n", vec![], "did you mean `spring.q`?"),
        (
            "time,x\n0,1\n",
            vec![],
            "the run's columns are mass.p, spring.q",
        ),
        (
            "time,spring.q\n0,1\n0.5,2\n0.2,3\n",
            vec![],
            "not after the one before",
        ),
        (
            "time,spring.q\n-1,1\n0.5,2\n",
            vec![],
            "before the run does",
        ),
        ("time,spring.q\n0,1\n1,x\n", vec![], "not a finite number"),
        (
            "time,spring.q\n0,1\n1,2\n",
            vec!["--bounds", "k=5:1"],
            "LOW < HIGH",
        ),
        (
            "time,spring.q\n0,1\n1,2\n",
            vec!["--bounds", "k=300:"],
            "outside its bounds",
        ),
        (
            "time,spring.q\n0,1\n1,2\n",
            vec!["--bounds", "m=0:"],
            "not among --params",
        ),
    ] {
        std::fs::write(bad, text).expect("a file");
        let mut all = vec!["fit", model, "--data", bad, "--params", "k,b", "-o", out];
        all.extend(args);
        let o = bgl(&all);
        assert_eq!(o.status.code(), Some(2), "{text:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{text:?}: {}", stderr(&o));
        assert!(!std::path::Path::new(out).exists(), "{text:?} wrote a file");
    }
    let o = bgl(&["fit", model, "--data", bad, "--params", "kk", "-o", out]);
    assert!(stderr(&o).contains("did you mean `k`?"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's sensitivity and fit commands print what the README shows (the fit on the
/// committed measurements; its plot left out here).
#[test]
fn the_readmes_sensitivity_and_fit_output_is_what_bgl_prints() {
    let readme = common::read("README.md");
    for command in ["$ bgl sensitivity ", "$ bgl fit "] {
        let at = readme
            .find(command)
            .unwrap_or_else(|| panic!("{command} in the README"));
        let block = &readme[at..];
        let block = &block[..block.find("```").expect("the block ends")];
        let (line, shown) = block.split_once('\n').expect("a command and its output");
        let words: Vec<&str> = line[2..].split_whitespace().skip(1).collect();
        let mut args = Vec::new();
        let mut skip = false;
        for w in words {
            if skip {
                skip = false;
            } else if w == "--plot" {
                skip = true;
            } else {
                args.push(w);
            }
        }
        let o = bgl(&args);
        assert_eq!(o.status.code(), Some(0), "{line}: {}", stderr(&o));
        assert_eq!(stdout(&o), shown, "{line}");
    }
}

/// A model without states: i = U·sin(t)/R, so ∂i/∂U = sin(t)/R exactly at every row.
#[test]
fn a_model_without_states_has_the_sensitivities_of_its_outputs() {
    let s = session("tests/data/exports/nostate.bgl");
    let sens = s.sensitivities(&tight(), &["U"]).expect("sensitivities");
    let i = sens
        .trajectory
        .names
        .iter()
        .position(|n| n == "i")
        .expect("i");
    for (t, by) in sens.trajectory.times.iter().zip(&sens.by[0]) {
        assert!((by[i] - t.sin() / 4.0).abs() < 1e-15, "{t}: {}", by[i]);
    }
}

/// Relative sensitivities over time (`--relative`): a capacitor discharging through a
/// resistor, q = q0·exp(−t/(R·C)), has ∂ln q/∂ln R = ∂ln q/∂ln C = t/(R·C) (here t) and
/// ∂ln q/∂ln q0 = 1 at every time. Bound: 1e-8 (rtol 1e-10 of q, over q's own scale).
#[test]
fn relative_sensitivities_over_time_follow_the_closed_form() {
    let dir = std::env::temp_dir().join(format!("bgl-relative-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let model = dir.join("discharge.bgl");
    std::fs::write(
        &model,
        r#"model Discharge
  parameter Real R = 2;
  parameter Real Cap = 0.5;
  parameter Real q0 = 3;
  C c(C = Cap, q0 = q0);
  R r(R = R);
  bond c -> r;
  experiment(stop = 2, interval = 0.1);
end Discharge;
"#,
    )
    .expect("the model");
    let o = bgl(&[
        "sensitivity",
        model.to_str().expect("a path"),
        "--params",
        "R,Cap,q0",
        "--relative",
        "--rtol",
        "1e-10",
    ]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let mut lines = out.lines();
    assert_eq!(
        lines.next(),
        Some("time,dln(c.q)/dln(R),dln(c.q)/dln(Cap),dln(c.q)/dln(q0)")
    );
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.parse().expect("a number"))
            .collect();
        let t = v[0];
        for (got, want) in [(v[1], t), (v[2], t), (v[3], 1.0)] {
            assert!((got - want).abs() < 1e-8, "t = {t}: {got} against {want}");
        }
        rows += 1;
    }
    assert_eq!(rows, 21);
}

/// A sensitivity run watches what a plain run watches: a diode that conducts only near
/// the supply's crests, for a fraction of each step, was stepped over by the sensitivity
/// runs (v = 0.008 instead of 0.0897 without the wire; 2e-15 instead of 0.178 with it,
/// where the diode's voltage is an algebraic variable and IDA integrates). Both models
/// are checked against RK4 (`common::crest_voltage_from`, 10⁶ steps a second): the value
/// to 1e-3 as the plain runs are (`nonlinear.rs`), and ∂v/∂U to 2e-3 of a central
/// difference of RK4 runs at U ± 0.01 (the difference errs by about (0.01/5)² = 4e-6 of
/// it; the rest is the solver's error over 100 switchings at its default rtol).
#[test]
fn a_sensitivity_run_does_not_step_over_a_relation_true_only_between_steps() {
    for (drop, wire) in [(4.9, None), (4.8, Some(5.0))] {
        let mut s = Session::new();
        s.load_text("crest.bgl", &common::crest_model(drop, wire))
            .expect("the model loads");
        let sens = s
            .sensitivities(&SimulationOptions::default(), &["U"])
            .expect("sensitivities");
        let v = sens
            .trajectory
            .names
            .iter()
            .position(|n| n == "v")
            .expect("v");
        let last = sens.trajectory.rows.len() - 1;
        let r = wire.unwrap_or(0.0);
        let reference = common::crest_voltage_from(5.0, drop, r, 1.0);
        let got = sens.trajectory.rows[last][v];
        assert!(
            (got - reference).abs() < 1e-3 * reference,
            "drop {drop}: v = {got} against RK4's {reference}"
        );
        let h = 0.01;
        let slope = (common::crest_voltage_from(5.0 + h, drop, r, 1.0)
            - common::crest_voltage_from(5.0 - h, drop, r, 1.0))
            / (2.0 * h);
        let by_u = sens.by[0][last][v];
        assert!(
            (by_u - slope).abs() < 2e-3 * slope,
            "drop {drop}: dv/dU = {by_u} against RK4's difference {slope}"
        );
    }
}
