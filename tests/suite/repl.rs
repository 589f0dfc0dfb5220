//! The REPL driven as its users drive it, line by line, checked against the oscillator's
//! analytic response: m q'' + R q' + q/C = F, with a unit step force from rest.

use crate::common;
use bgl::repl::Repl;
use bgl::Session;

const OSCILLATOR: &str = "model Oscillator
  parameter Real k = 100, m = 1;
  Se push(e = 1);  I mass(I = m);  C spring(C = 1/k);  1 v;
  bond push -> v;  bond v -> mass;  bond v -> spring;
  experiment(stop = 1, interval = 0.01);
end Oscillator;
";

fn repl_with(model: &str) -> (Repl, tempfile_path::Dir) {
    let dir = tempfile_path::Dir::new();
    let path = dir.0.join("oscillator.bgl");
    std::fs::write(&path, model).expect("write the model");
    let mut repl = Repl::new(Session::new());
    let loaded = repl.load(&path).text;
    assert!(loaded.contains("2 states"), "{loaded}");
    (repl, dir)
}

/// The number a line printed alone (an expression's value).
fn value(repl: &mut Repl, line: &str) -> f64 {
    let text = repl.line(line).text;
    text.trim()
        .parse()
        .unwrap_or_else(|_| panic!("`{line}` gave {text}"))
}

/// The last run ended at t = 1 with k = 400: q(1) = (1 − cos(ω)) / k with ω = √(k/m) =
/// 20; the run's tolerance (rtol 1e-6) over three periods leaves a phase error of about
/// 1e-4 of the range 2/k.
fn assert_stiff_spring_at_one_second(repl: &mut Repl) {
    let q = value(repl, "spring.q");
    let exact = (1.0 - 20f64.cos()) / 400.0;
    assert!(
        (q - exact).abs() < 1e-4 * 2.0 / 400.0,
        "{q} against {exact}"
    );
}

/// The largest value of one column of the last run, as `:show` prints it.
fn shown_max(repl: &mut Repl, column: &str) -> f64 {
    let shown = repl.line(&format!(":show {column}")).text;
    shown
        .lines()
        .nth(1)
        .and_then(|l| l.split_whitespace().nth(4))
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{shown}"))
}

/// A folder of its own for each test, removed after it.
mod tempfile_path {
    pub struct Dir(pub std::path::PathBuf);
    impl Dir {
        pub fn new() -> Dir {
            static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
            let n = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            let d = std::env::temp_dir().join(format!("bgl-repl-{}-{n}", std::process::id()));
            std::fs::create_dir_all(&d).expect("a temporary folder");
            Dir(d)
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[test]
fn a_parameter_set_at_the_prompt_changes_the_next_run() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    assert_eq!(value(&mut repl, "k/m"), 100.0);
    assert_eq!(value(&mut repl, "k/m;"), 100.0);
    assert_eq!(repl.line(":set k = 4*100").text, "k = 400\n");
    assert!(repl.line(":sim 1").text.contains("101 rows"));
    assert_stiff_spring_at_one_second(&mut repl);
    // `:show` gives the largest stretch, 2/k, at the first peak π/ω or a later one.
    let max = shown_max(&mut repl, "spring.q");
    assert!((max - 2.0 / 400.0).abs() < 1e-6, "{max}");
}

/// An element's argument is set at the prompt by its full name, as `--set` sets it: the
/// spring's compliance 1/400 gives the same run as k = 400 (q(1) = (1 − cos 20)/400).
#[test]
fn an_elements_argument_is_set_at_the_prompt() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    assert_eq!(
        repl.line(":set spring.C = 1/400").text,
        "spring.C = 0.0025\n"
    );
    assert!(repl.line(":params").text.contains("spring.C = 0.0025"));
    assert!(repl.line(":sim 1").text.contains("101 rows"));
    assert_stiff_spring_at_one_second(&mut repl);
    let refused = repl.line(":set mass.p = 1").text;
    assert!(refused.contains("given no `p`"), "{refused}");
}

/// `der(x)` at the prompt is the rate of the state x at the last run's end, as the
/// model's equations give it (checked against the same balance typed by hand: the push
/// of 1 less the spring's k·q moves the mass, whose velocity p/m stretches the spring);
/// `der(x) = …;` still declares one.
#[test]
fn a_states_rate_is_asked_for_with_der() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    assert!(repl.line(":sim 1").text.contains("101 rows"));
    let pairs = [
        ("der(mass.p)", "1 - k*spring.q"),
        ("der(spring.q)", "mass.p/m"),
    ];
    for (rate, balance) in pairs {
        let (got, expected) = (value(&mut repl, rate), value(&mut repl, balance));
        assert!(
            (got - expected).abs() <= 1e-12 * expected.abs().max(1.0),
            "{rate} = {got}, {balance} = {expected}"
        );
    }
    let unknown = repl.line("der(mass.q)").text;
    assert!(unknown.contains("did you mean `der(mass.p)`?"), "{unknown}");
    // A declared state and its rate: x = 2·t.
    repl.line("state Real x(start = 0);");
    repl.line("der(x) = 2;");
    assert!(repl.line(":sim 1").text.contains("101 rows"));
    assert!((value(&mut repl, "x") - 2.0).abs() < 1e-9);
    assert_eq!(value(&mut repl, "der(x)"), 2.0);
}

/// Any variable of the model at the prompt, not only the run's columns: from the model's
/// own equations at the run's end, each equal to what the states there make it (the
/// spring's force k·q, the mass's velocity p/m, the 1-junction's flow, bond 3's effort,
/// the source's effort); the model is left as it was. A name the model does not have is
/// still an error that says what it might be.
#[test]
fn any_variable_of_the_model_is_evaluated_at_the_runs_end() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    repl.line("parameter Real x = 0;");
    assert!(repl.line(":sim 1").text.contains("101 rows"));
    let pairs = [
        ("spring.e", "k*spring.q"),
        ("mass.f", "mass.p/m"),
        ("v.f", "mass.p/m"),
        ("2*spring.f + push.e", "2*mass.p/m + 1"),
        ("x + bond[3].e", "k*spring.q"),
        ("bond[3].e", "k*spring.q"),
        ("bond [3].f*1", "mass.p/m"),
    ];
    for (variable, from_states) in pairs {
        let (got, expected) = (value(&mut repl, variable), value(&mut repl, from_states));
        assert!(
            (got - expected).abs() <= 1e-12 * expected.abs().max(1.0),
            "{variable} = {got}, {from_states} = {expected}"
        );
    }
    let unknown = repl.line("sprig.e").text;
    assert!(
        unknown.contains("E0201") && unknown.contains("spring"),
        "{unknown}"
    );
    assert!(
        repl.line(":eq").text.contains("der(mass.p)"),
        "the model is as it was"
    );
    assert!(!repl.line(":eq").text.contains("_bgl_typed_value"));
}

/// A DAE's rates at the prompt: the tank of `common::DRAIN` drains through an orifice and
/// a pipe, a nonlinear loop the run leaves to IDA, whose unknowns its columns do not
/// hold. `der(tank.volume.q)` settles them at the run's final volume, and is the flow out
/// there ([`common::drain_outflow`]), negated. Settling stops at residuals of 1e-12 of
/// the unknown's size, so 1e-9 relative is left for rounding.
#[test]
fn a_daes_rate_at_the_prompt_settles_its_algebraic_unknowns() {
    let dir = tempfile_path::Dir::new();
    let path = dir.0.join("drain.bgl");
    std::fs::write(&path, common::DRAIN).expect("write the model");
    let mut repl = Repl::new(Session::new());
    assert!(repl.load(&path).text.contains("1 state"));
    assert!(repl.line(":sim 30").text.contains("(IDA"));
    let flow = common::drain_outflow(value(&mut repl, "tank.volume.q"));
    let rate = value(&mut repl, "der(tank.volume.q)");
    assert!(
        (rate + flow).abs() <= 1e-9 * flow,
        "der(tank.volume.q) = {rate}, the flow out {flow}"
    );
}

#[test]
fn commands_may_be_typed_without_their_colon() {
    let (mut repl, dir) = repl_with(OSCILLATOR);
    // As at OMShell's or Python's prompt: `load FILE`, `set`, `sim`, `help`, `quit`.
    let path = dir.0.join("oscillator.bgl");
    let loaded = repl.line(&format!("load {}", path.display())).text;
    assert!(loaded.contains("2 states"), "{loaded}");
    assert_eq!(repl.line("set k = 400").text, "k = 400\n");
    assert!(repl.line("sim").text.contains("101 rows"));
    assert_stiff_spring_at_one_second(&mut repl);
    assert!(repl.line("help").text.contains(":load FILE"));
    assert_eq!(repl.prompt(), "bgl> ");
    // A name of the model's stays a name: a parameter called `check` is evaluated.
    repl.line("parameter Real check = 7;");
    assert_eq!(value(&mut repl, "check"), 7.0);
    assert!(repl.line("check k").text.contains("2 states"));
    assert!(repl.line("quit").quit && repl.line("exit").quit);
}

#[test]
fn declarations_over_several_lines_and_changes_build_a_model() {
    let (mut repl, dir) = repl_with(OSCILLATOR);
    // An element typed before its bond: the model is incomplete, not refused.
    assert_eq!(repl.line("R damper(").text, "");
    assert_eq!(repl.prompt(), "...> ");
    let incomplete = repl.line("  R = 10);").text;
    assert!(
        incomplete.contains("E0303") && incomplete.contains("not complete"),
        "{incomplete}"
    );
    assert!(repl.line(":sim").text.contains("not complete"));
    assert!(repl.line("bond v -> damper;").text.contains("4 elements"));
    repl.line(":sim 1");
    // ζ = R/(2√(km)) = 0.5, ω = 10 at k = 100: q = (1 − e^(−ζωt)(cos ω_d t + ζ/√(1−ζ²)
    // sin ω_d t))/k, whose largest value on the output grid `:show` reports (to the
    // run's tolerance, 1e-5 of it here).
    let max = shown_max(&mut repl, "spring.q");
    let (zeta, omega) = (0.5f64, 10.0f64);
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let q = |t: f64| {
        (1.0 - (-zeta * omega * t).exp()
            * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
            / 100.0
    };
    let peak = (0..=100).map(|i| q(i as f64 * 0.01)).fold(0.0, f64::max);
    assert!((max - peak).abs() < 1e-5 * peak, "{max} against {peak}");
    // Saved, the model loads again to the same equations.
    let equations = repl.line(":eq").text;
    let saved = dir.0.join("saved.bgl");
    assert!(repl
        .line(&format!(":save {}", saved.display()))
        .text
        .starts_with("saved"));
    let mut again = Repl::new(Session::new());
    again.load(&saved);
    assert_eq!(again.line(":eq").text, equations);
    // A value set at the prompt is saved as the parameter's binding.
    repl.line(":set k = 250");
    repl.line(&format!(":save {}", saved.display()));
    let mut again = Repl::new(Session::new());
    again.load(&saved);
    assert_eq!(value(&mut again, "k"), 250.0);
    // Plotted in the terminal, and to an SVG file with the column named in it.
    let plot = repl.line(":plot spring.q").text;
    assert!(
        plot.contains("* spring.q") && plot.lines().count() > 16,
        "{plot}"
    );
    let svg = dir.0.join("q.svg");
    let said = repl
        .line(&format!(":plot spring.q to {}", svg.display()))
        .text;
    assert!(said.starts_with("plotted spring.q"), "{said}");
    let drawn = std::fs::read_to_string(&svg).expect("the plot");
    assert!(drawn.starts_with("<svg") && drawn.contains("spring.q"));
    // The graph, with the damper's bond: four bonds, strokes included.
    let graph = repl.line(":graph").text;
    assert_eq!(
        graph.lines().filter(|l| l.contains(" -> ")).count(),
        4,
        "{graph}"
    );
    assert!(graph.contains("R: damper"));
    let picture = dir.0.join("g.svg");
    let said = repl.line(&format!(":graph to {}", picture.display())).text;
    assert!(said.starts_with("wrote"), "{said}");
    let drawn = std::fs::read_to_string(&picture).expect("the drawing");
    assert_eq!(drawn.matches("class=\"bond\"").count(), 4, "{drawn}");
    assert!(drawn.contains(">R: damper</text>"), "{drawn}");
    // Undone, the damper is gone.
    assert!(repl.line(":undo").text.contains("3 elements"));
    assert!(repl.line(":del damper").text.contains("nothing called"));
}

#[test]
fn mistakes_are_diagnostics_and_the_session_goes_on() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    for (line, code) in [
        (":frobnicate", "E0601"),
        (":set nosuch = 1", "E0601"),
        (":show", "E0601"),
        ("nosuch + 1", "E0201"),
        ("sin(1, 2)", "E0208"),
        ("1 + )", "E0101"),
        (":tf push.e nowhere", "E0601"),
        (":sim -1", "E0601"),
    ] {
        let text = repl.line(line).text;
        assert!(text.contains(code), "`{line}` gave {text}");
    }
    // A parameter left out is no parameter called ``; help on what is not a command says so.
    let unnamed = repl.line(":set = 3").text;
    assert!(unnamed.contains("sets nothing"), "{unnamed}");
    // A value that cannot be worked out says why, with the name it may have meant; one
    // that is not finite says what it came to; one left out says so.
    let typo = repl.line(":set k = mm*2").text;
    assert!(
        typo.contains("E0201")
            && typo.contains("`mm` has no value here")
            && typo.contains("did you mean `m`?"),
        "{typo}"
    );
    let infinite = repl.line(":set k = m/0").text;
    assert!(
        infinite.contains("`m/0` is inf, not a finite value"),
        "{infinite}"
    );
    let empty = repl.line(":set k =").text;
    assert!(empty.contains("`:set k =` gives no value"), "{empty}");
    let help = repl.line(":help simm").text;
    assert!(
        help.starts_with("`:simm` is not a command (did you mean `:sim`?)")
            && help.contains(":load"),
        "{help}"
    );
    // Printed to twelve digits.
    let pi = value(&mut repl, "if k > 50 then atan2(1, 1)*4 else 0");
    assert!((pi - std::f64::consts::PI).abs() < 1e-11, "{pi}");
    // A command ends a declaration left unfinished, which is dropped; so does Ctrl-C.
    assert_eq!(repl.line("R leak(R = "), bgl::repl::Reply::default());
    let said = repl.line(":params").text;
    assert!(
        said.starts_with("(the unfinished declaration was dropped)\nk = 100"),
        "{said}"
    );
    assert_eq!(repl.prompt(), "bgl> ");
    repl.line("R leak(");
    assert!(repl.clear_pending() && !repl.clear_pending());
    // An expression with a bracket open or an operator last continues on the next line.
    assert_eq!(repl.line("k *"), bgl::repl::Reply::default());
    assert_eq!(repl.prompt(), "...> ");
    assert_eq!(repl.line("(2"), bgl::repl::Reply::default());
    assert_eq!(value(&mut repl, "+ 1)"), 300.0);
    assert_eq!(repl.prompt(), "bgl> ");
    // At the end of the input, what is unfinished is answered as it stands.
    repl.line("k +");
    assert!(repl.finish().text.contains("E0102"));
    assert_eq!(repl.finish(), bgl::repl::Reply::default());
    // Nothing to do is no error.
    for nothing in ["", "  ", ";", " ; ", "// a comment"] {
        assert_eq!(
            repl.line(nothing),
            bgl::repl::Reply::default(),
            "`{nothing}`"
        );
    }
    assert!(repl.line(":quit").quit);
}

#[test]
fn completion_offers_commands_and_the_models_names() {
    let (repl, _dir) = repl_with(OSCILLATOR);
    let names = repl.session().names();
    assert_eq!(
        bgl::repl::completions(":si", 3, &names),
        (0, vec![":sim".to_string()])
    );
    let (start, found) = bgl::repl::completions(":set spr", 8, &names);
    assert_eq!(start, 5);
    assert_eq!(found, vec!["spring".to_string(), "spring.q".to_string()]);
    // The library's components, by qualified name.
    let (_, found) = bgl::repl::completions("Mechanical.Ma", 13, &names);
    assert!(found.iter().any(|c| c == "Mechanical.Mass"), "{found:?}");
}

/// `bgl repl` on the oscillator with `script` on standard input: its exit code and output.
fn run_script(script: &str) -> (Option<i32>, String) {
    use std::io::Write;
    let dir = tempfile_path::Dir::new();
    let path = dir.0.join("oscillator.bgl");
    std::fs::write(&path, OSCILLATOR).expect("write the model");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_bgl"))
        .arg("repl")
        .arg(&path)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("bgl runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(script.as_bytes())
        .expect("the script");
    let out = child.wait_with_output().expect("bgl ends");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).to_string(),
    )
}

#[test]
fn the_command_runs_a_script_from_standard_input() {
    let (code, text) = run_script(":params\n:eq campg\nk*2\n");
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("k = 100\nm = 1\n") && text.contains("\n200\n"),
        "{text}"
    );
}

/// A script from a pipe fails as a command does: 1 if a reply was a model error, 2 if
/// its errors were all usage errors, 0 if none (a warning is not an error).
#[test]
fn a_script_with_an_error_exits_with_its_code() {
    let (code, text) = run_script(":params\nk*2\n");
    assert_eq!(code, Some(0), "{text}");
    // An unknown command, then a model error (a bond to nothing), then a good line: the
    // script goes on to the end, and the model error decides.
    let (code, text) = run_script(":frobnicate\nbond v -> nowhere;\nk*2\n");
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("\n200\n"), "the script went on: {text}");
    let (code, text) = run_script(":frobnicate\n:quit\n");
    assert_eq!(code, Some(2), "{text}");
}

/// A whole session as a person sees it (the snapshot was read line by line: each value
/// is checked above or follows from the model by hand).
#[test]
fn a_session_transcript() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    let script = [
        ":help set",
        ":params",
        "k/m",
        ":eq",
        ":set m = 4",
        ":modes",
        "0 far;",
        ":undo",
        "R damper(R = 40); bond v -> damper;",
        ":tf push.e spring.q",
        ":del v -> damper",
        ":undo",
        ":sim 1",
        ":show spring.q",
        "sqrt(k/m)",
    ];
    let mut transcript = String::new();
    for line in script {
        transcript.push_str(&format!("{}{line}\n", repl.prompt()));
        transcript.push_str(&repl.line(line).text);
    }
    insta::assert_snapshot!(transcript);
}

/// A file that does not load, or cannot be read, leaves the model before it loaded with
/// its values, its additions and its last run, as OMShell's `loadFile` does.
#[test]
fn a_failed_load_keeps_the_model_loaded_before() {
    let (mut repl, dir) = repl_with(OSCILLATOR);
    assert_eq!(repl.line(":set k = 400").text, "k = 400\n");
    let added = repl.line("R drag(R = 2); bond v -> drag;").text;
    assert!(added.contains("Oscillator: 4 elements"), "{added}");
    assert!(repl.line(":sim 1").text.contains("101 rows"));
    let before = value(&mut repl, "spring.q");
    let broken = dir.0.join("broken.bgl");
    std::fs::write(&broken, "model Broken\n  R r(R = );\nend Broken;\n").expect("write");
    for path in [broken, dir.0.join("missing.bgl")] {
        let text = repl.line(&format!(":load {}", path.display())).text;
        assert!(text.contains("Error"), "{text}");
        assert!(
            text.contains("`Oscillator` is still loaded, as it was"),
            "{text}"
        );
        assert_eq!(value(&mut repl, "k"), 400.0);
        assert_eq!(value(&mut repl, "spring.q"), before);
        assert!(repl.line(":check").text.contains("Oscillator: 4 elements"));
    }
    // A file that loads replaces it.
    let other = dir.0.join("other.bgl");
    std::fs::write(&other, OSCILLATOR.replace("Oscillator", "Other")).expect("write");
    assert!(repl
        .line(&format!(":load {}", other.display()))
        .text
        .contains("Other:"));
}

/// A model typed whole at the prompt replaces the one loaded; its run is the RC
/// discharge q(t) = q0·exp(−t/(RC)), within the default tolerance (rtol 1e-6, whose
/// global error over one time constant stays below 1e-5 relative).
#[test]
fn a_model_typed_at_the_prompt_replaces_the_one_loaded() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    for line in [
        "model Decay \"an RC discharge\"",
        "  parameter Real R = 2, C = 0.5;",
        "  C cap(C = C, q0 = 1);  R res(R = R);  0 node;",
        "  bond node -> cap;",
        "  bond node -> res;",
    ] {
        assert_eq!(repl.line(line).text, "", "{line}");
        assert_eq!(repl.prompt(), "...> ");
    }
    let loaded = repl.line("end Decay;  // RC = 1 s").text;
    assert!(loaded.starts_with("Decay: 2 elements"), "{loaded}");
    assert!(repl.line(":sim 1").text.contains("rows"));
    let q = value(&mut repl, "cap.q");
    let exact = (-1.0f64).exp();
    assert!((q - exact).abs() < 1e-5 * exact, "{q} against {exact}");
    // One with an error leaves it; a command drops one unfinished.
    repl.line("model Bad");
    repl.line("  R r(R = );");
    let text = repl.line("end Bad;").text;
    assert!(text.contains("`Decay` is still loaded"), "{text}");
    repl.line("model Half");
    assert!(repl
        .line(":check")
        .text
        .starts_with("(the unfinished model was dropped)\nDecay:"));
    // Whole on one line (it waited for an `end` on a line of its own, and took the
    // commands after it into the model), and its end after its last declaration.
    let text = repl
        .line("model Leak C tank(C = 2, q0 = 1); R pipe(R = 3); 0 n; bond n -> tank; bond n -> pipe; end Leak;")
        .text;
    assert!(text.starts_with("Leak: 2 elements"), "{text}");
    assert_eq!(repl.prompt(), "bgl> ");
    repl.line("model Two");
    repl.line("  I m(I = 1); Se f(e = 1); 1 j;");
    let text = repl
        .line("  bond f -> j; bond j -> m; end Two; // a push")
        .text;
    assert!(text.starts_with("Two: 2 elements"), "{text}");
    // `end` must be the word: `blend Two;` is no end.
    repl.line("model Three");
    assert_eq!(repl.line("  R blend Three;").text, "");
    assert_eq!(repl.prompt(), "...> ");
}

/// Every function a law may call can be evaluated at the prompt, with Modelica's
/// definitions (the derived ones, `mod` to `integer`, were refused there as "not a
/// function"): mod(a, b) = a − floor(a/b)·b, div truncates towards zero, rem(a, b) =
/// a − div(a, b)·b, integer is floor, ceil(x) = −floor(−x).
#[test]
fn the_prompt_evaluates_every_function_of_the_language() {
    let (mut repl, _dir) = repl_with(OSCILLATOR);
    let (a, b) = (-7.0_f64, 3.0_f64);
    let div = (a / b).trunc();
    for (line, want) in [
        ("mod(-7, 3)", a - (a / b).floor() * b),
        ("rem(-7, 3)", a - div * b),
        ("div(-7, 3)", div),
        ("integer(-2.5)", (-2.5_f64).floor()),
        ("ceil(-2.5)", (-2.5_f64).ceil()),
        ("hypot(3, 4)", 5.0),
        ("pow(2, 10)", 1024.0),
        ("atan2(1, -1)", 1.0_f64.atan2(-1.0)),
    ] {
        let got = value(&mut repl, line);
        assert!(
            (got - want).abs() <= 1e-11 * want.abs().max(1.0),
            "{line}: {got}, want {want}"
        );
    }
    assert!(repl.line("mod(1)").text.contains("E0208"));
}

/// A model without states at the prompt: its run names no steps (only its clock would
/// have them), its value follows its switch, and `:modes` says there are none rather than
/// printing an empty table.
#[test]
fn a_model_without_states_runs_and_has_no_modes() {
    let mut repl = Repl::new(Session::new());
    repl.line("model S");
    repl.line("  Se s(e = if time > 0.5 then 1 else 0); R r(R = 2); bond s -> r;");
    repl.line("  output Real i = r.f;");
    repl.line("  experiment(stop = 1, interval = 0.25);");
    let loaded = repl.line("end S;").text;
    assert!(loaded.contains("0 states"), "{loaded}");
    let ran = repl.line(":sim").text;
    assert!(
        ran.contains("5 rows, 1 events (nothing to integrate)") && !ran.contains("steps"),
        "{ran}"
    );
    assert_eq!(value(&mut repl, "i"), 0.5);
    assert!(repl
        .line(":modes")
        .text
        .starts_with("no states, so no modes"));
}
