//! No input makes bgl panic: thousands of mutations of the examples and of the bad models
//! go through every stage, and each either passes or gives diagnostics.

use crate::common;

use bgl::diagnostics::code;
use bgl::pipeline::{self, SimulationOptions};
use bgl::source::Sources;

/// A small deterministic generator, so that a failure can be replayed.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const PIECES: [&str; 40] = [
    ";",
    "(",
    ")",
    "->",
    "bond",
    "1",
    "0",
    "end",
    "model",
    "=",
    ",",
    "\"",
    "/*",
    "*/",
    ".",
    "x",
    "C",
    "TF",
    "time",
    "1e999",
    "^",
    "-",
    "\n",
    "é",
    "if",
    "then",
    "else",
    ">",
    "<=",
    "and",
    "not",
    "interp(",
    "der(",
    "state Real",
    "table t = [",
    "]",
    ".e",
    ".p",
    "bond[2].f",
    "when",
];

fn mutate(text: &str, rng: &mut Lcg) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(chars.len() + 1);
        match rng.below(3) {
            0 if at < chars.len() => {
                let len = 1 + rng.below(12).min(chars.len() - at - 1);
                chars.drain(at..at + len);
            }
            1 => {
                let piece: Vec<char> = PIECES[rng.below(PIECES.len())].chars().collect();
                chars.splice(at..at, piece);
            }
            _ => {
                // Move a slice elsewhere: statements out of order, bonds duplicated.
                let from = rng.below(chars.len());
                let len = rng.below(30).min(chars.len() - from);
                let slice: Vec<char> = chars[from..from + len].to_vec();
                let to = rng.below(chars.len() + 1);
                chars.splice(to..to, slice);
            }
        }
    }
    chars.into_iter().collect()
}

#[test]
fn mutated_models_never_panic() {
    let mut seeds = Vec::new();
    for dir in ["examples", "tests/data/errors"] {
        for entry in std::fs::read_dir(common::root().join(dir)).expect("folder") {
            let path = entry.expect("entry").path();
            if path.extension().and_then(|e| e.to_str()) == Some("bgl") {
                seeds.push(std::fs::read_to_string(path).expect("read"));
            }
        }
    }
    let mut rng = Lcg(2026);
    let options = SimulationOptions {
        stop: Some(0.05),
        interval: Some(0.01),
        ..SimulationOptions::default()
    };
    let (mut passed, mut rejected) = (0, 0);
    for case in 0..4000 {
        let text = mutate(&seeds[case % seeds.len()], &mut rng);
        let mut sources = Sources::new();
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            match pipeline::analyse(&mut sources, "fuzz.bgl", &text) {
                Ok(a) => {
                    let _ = bgl::report::equations_text(&a, bgl::equations::Style::Campg);
                    let _ = pipeline::simulate(&a, &options);
                    true
                }
                Err(diags) => {
                    assert!(!diags.is_empty());
                    let _ = bgl::diagnostics::render(&diags, &sources, false);
                    let _ = bgl::diagnostics::to_json(&diags, &sources);
                    false
                }
            }
        }));
        match outcome {
            Ok(true) => passed += 1,
            Ok(false) => rejected += 1,
            Err(_) => panic!("case {case} panicked on:\n{text}"),
        }
    }
    // Both kinds must occur, or the mutations test nothing.
    assert!(
        passed > 100 && rejected > 100,
        "{passed} passed, {rejected} rejected"
    );
}

/// A condition that switches faster than the solver steps is stepped over (here it holds
/// 0.45 % of the time, so the mean of `m.p` should be about 0.0045; the run gives 1e-7):
/// that is said, with the interval and a step that resolves it. A slow condition is not.
#[test]
fn conditions_switching_faster_than_the_steps_are_warned_of() {
    let model = |law: &str| {
        format!(
            "model Alias
  Se s(e = {law});  I m(I = 1);  R r(R = 1);  1 j;
  bond s -> j;  bond j -> m;  bond j -> r;
  experiment(stop = 10, interval = 0.1);
end Alias;"
        )
    };
    let fast = common::analyse_text(
        "alias.bgl",
        &model("if sin(1e5*time) > 0.9999 then 1 else 0"),
    );
    let run = common::simulate(&fast, &SimulationOptions::default());
    let w: Vec<_> = run
        .warnings
        .iter()
        .filter(|w| w.code == code::ALIASED_EVENTS)
        .collect();
    assert_eq!(w.len(), 1, "{:?}", run.warnings);
    assert!(
        w[0].message.contains("every 0.0000314 s"),
        "{}",
        w[0].message
    );
    assert!(w[0]
        .help
        .as_deref()
        .unwrap_or("")
        .contains("--max-step 0.00000628"));
    let slow = common::analyse_text("slow.bgl", &model("if sin(time) > 0.5 then 1 else 0"));
    let run = common::simulate(&slow, &SimulationOptions::default());
    assert!(run.warnings.is_empty(), "{:?}", run.warnings);
}

/// A run that fails inside a component is blamed where the user wrote it: the instance
/// in the model's own file, with the element in the library as a secondary label, and
/// the law that went wrong (the user's spring, infinite) in a note.
#[test]
fn a_failure_inside_a_component_points_at_the_users_instance() {
    let text = "model CompBlow
  import Mechanical.*;
  Mass cart(m = 1, v0 = 1);
  C spring(e = -1e3*q^3);  1 v;
  bond v -> cart.a;  bond v -> spring;
  experiment(stop = 10);
end CompBlow;";
    let mut sources = Sources::new();
    let a = pipeline::analyse(&mut sources, "blow.bgl", text).expect("analyses");
    let d = pipeline::simulate(&a, &SimulationOptions::default()).expect_err("blows up");
    let primary = d[0]
        .labels
        .iter()
        .find(|l| l.primary)
        .expect("a primary label");
    assert_eq!(primary.span.file, a.file, "{:?}", d[0]);
    assert!(
        primary.message.contains("cart.mass.p"),
        "{}",
        primary.message
    );
    let secondary = d[0]
        .labels
        .iter()
        .find(|l| !l.primary)
        .expect("the element");
    assert_ne!(secondary.span.file, a.file);
    assert!(
        d[0].notes.iter().any(|n| n.contains("spring.q")),
        "{:?}",
        d[0].notes
    );
}

/// A stop time so far off that the first output time (a 500th of it) makes the solver's
/// first step too long fails at the start, and says that the interval is why; a nearer one
/// does not say so.
#[test]
fn a_first_output_time_too_far_off_is_named_as_the_cause() {
    let text = "model Far
  parameter Real k = 100;
  Se push(e = 1);  1 v;  I mass(I = 1);  C spring(C = 1/k);  R damper(R = 1);
  bond push -> v;  bond v -> mass;  bond v -> spring;  bond v -> damper;
end Far;";
    let mut sources = Sources::new();
    let a = pipeline::analyse(&mut sources, "far.bgl", text).expect("analyses");
    let far = SimulationOptions {
        stop: Some(1e100),
        ..SimulationOptions::default()
    };
    let d = pipeline::simulate(&a, &far).expect_err("fails at the start");
    assert_eq!(d[0].code, code::SOLVER_FAILURE, "{:?}", d[0]);
    assert!(d[0].message.contains("at t = 0"), "{}", d[0].message);
    let help = d[0].help.as_deref().unwrap_or("");
    assert!(help.contains("2e97 after the start"), "{help}");
    assert!(
        help.contains("give a shorter --interval or --stop"),
        "{help}"
    );
    let near = SimulationOptions {
        stop: Some(10.0),
        ..SimulationOptions::default()
    };
    assert!(pipeline::simulate(&a, &near).is_ok());
}

/// A file without end (a device) is refused once it passes the size bgl reads, rather
/// than read until memory runs out: as a model and as measurements.
#[test]
fn an_endless_input_file_is_refused_not_read_forever() {
    let o = crate::common::bgl(&["check", "/dev/zero"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(crate::common::stderr(&o).contains("larger than 64 MiB"));
    let o = crate::common::bgl(&[
        "fit",
        "examples/mass_spring_damper.bgl",
        "--data",
        "/dev/zero",
        "--params",
        "k",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(crate::common::stderr(&o).contains("larger than 64 MiB"));
}

/// Expressions are trees every stage walks recursively: one deeper than bgl reads (a sum
/// of two million terms, a million nested calls or minus signs) is a syntax error, not a
/// stack overflow; one just within the bound runs, here and from Python's ordinary stack
/// (python/tests).
#[test]
fn absurdly_deep_expressions_are_refused_not_overflowed() {
    let dir = std::env::temp_dir().join(format!("bgl-deep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let model = |law: &str| {
        format!("model Deep\n  Se s(e = {law}); R r(R = 1);\n  bond s -> r;\nend Deep;\n")
    };
    let deep = [
        vec!["time"; 2_000_000].join("+"),
        format!(
            "{}time{}",
            "max(1, ".repeat(1_000_000),
            ")".repeat(1_000_000)
        ),
        format!("{}time", "-".repeat(1_000_000)),
    ];
    for (k, law) in deep.iter().enumerate() {
        let file = dir.join(format!("deep{k}.bgl"));
        std::fs::write(&file, model(law)).expect("writes");
        let o = crate::common::bgl(&["check", &file.display().to_string()]);
        assert_eq!(o.status.code(), Some(1), "{}", crate::common::stderr(&o));
        let err = crate::common::stderr(&o);
        assert!(
            err.contains("[E0101]") && err.contains("more than 4000"),
            "{err}"
        );
    }
    let within = dir.join("within.bgl");
    let law = vec!["time"; bgl::syntax::MAX_DEPTH - 10].join("+");
    std::fs::write(&within, model(&law)).expect("writes");
    let out = dir.join("within.csv");
    let o = crate::common::bgl(&[
        "simulate",
        &within.display().to_string(),
        "-o",
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", crate::common::stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Thousands of mistakes in one file are reported in a moment, not after minutes: each
/// unknown name searched every name for a hint and each report indexed every file again,
/// so 20,000 unknown names took two minutes. The first screenful is printed with its
/// hints and the rest counted; the JSON lists every one, at its own line.
#[test]
fn thousands_of_mistakes_are_reported_quickly_and_counted() {
    let dir = std::env::temp_dir().join(format!("bgl-many-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let n = 20_000;
    let mut names = String::from("model Many\n  C c(C = 1); R r(R = 1);\n  bond c -> r;\n");
    let mut bonds = String::from("model Bonds\n");
    for k in 0..n {
        names.push_str(&format!("  output Real y{k} = zz{k};\n"));
        bonds.push_str(&format!("  C c{k}(C = 1);\n  bond c{k} -> j{k};\n"));
    }
    names.push_str("end Many;\n");
    bonds.push_str("end Bonds;\n");
    let cases = [
        ("names", &names, "E0201", format!("= zz{};", n - 1)),
        ("bonds", &bonds, "E0301", format!("-> j{};", n - 1)),
    ];
    let run = |args: [&str; 4]| {
        let args: Vec<String> = args
            .iter()
            .filter(|a| !a.is_empty())
            .map(|a| a.to_string())
            .collect();
        common::within(std::time::Duration::from_secs(30), move || {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            common::bgl(&args)
        })
    };
    for (file, text, code, last_use) in cases {
        let path = dir.join(format!("{file}.bgl")).display().to_string();
        std::fs::write(&path, text).expect("writes");
        let o = run(["check", &path, "", ""]);
        assert_eq!(o.status.code(), Some(1));
        let err = common::stderr(&o);
        assert_eq!(err.matches(&format!("[{code}]")).count(), 50, "{file}");
        assert!(
            err.contains(&format!("and {} more errors, not shown", n - 50)),
            "{file}: {}",
            &err[err.len().saturating_sub(300)..]
        );
        let o = run(["check", "--format", "json", &path]);
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
        let all = json["diagnostics"].as_array().expect("a list");
        assert_eq!(all.len(), n, "{file}");
        // The last one's line, found by the index rather than counted from the start.
        let last = &all[n - 1]["labels"][0];
        let line = text.lines().position(|l| l.contains(&last_use));
        assert_eq!(last["line"].as_u64(), line.map(|l| l as u64 + 1), "{file}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
