//! Helpers shared by the integration tests.
#![allow(dead_code)]

use bgl::pipeline::{self, Analysis, SimulationOptions, Trajectory};
use bgl::source::Sources;
use bgl::symbolic::{simplify, Expr, Func, Sym};
use bgl::syntax::ast::ExprKind;
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Duration;

/// Runs the `bgl` binary in the repository, without colours.
pub fn bgl(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_bgl"))
        .args(args)
        .current_dir(root())
        .env("NO_COLOR", "1")
        .output()
        .expect("bgl runs")
}

pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The texts of an SVG's `<text>` elements, trimmed; panics on SVG that is not well formed.
pub fn svg_texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("well-formed SVG");
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .map(|t| t.trim().to_string())
        .collect()
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn read(relative: &str) -> String {
    std::fs::read_to_string(root().join(relative)).unwrap_or_else(|e| panic!("{relative}: {e}"))
}

/// Analyses a file of the repository; panics with the rendered diagnostics on failure.
pub fn analyse(relative: &str) -> Analysis {
    analyse_text(relative, &read(relative))
}

pub fn analyse_text(name: &str, text: &str) -> Analysis {
    let mut sources = Sources::new();
    match pipeline::analyse(&mut sources, name, text) {
        Ok(a) => a,
        Err(d) => panic!("{}", bgl::diagnostics::render(&d, &sources, false)),
    }
}

/// Tight tolerances for comparisons with analytic solutions.
pub fn tight() -> SimulationOptions {
    SimulationOptions {
        rtol: Some(1e-10),
        atol: Some(1e-12),
        ..SimulationOptions::default()
    }
}

pub fn simulate(a: &Analysis, options: &SimulationOptions) -> Trajectory {
    pipeline::simulate(a, options).unwrap_or_else(|d| panic!("{d:?}"))
}

/// `f`'s answer, computed in a thread of its own, failing if it has not come within
/// `limit`: for runs that once never returned, so that a regression fails its test instead
/// of hanging the suite.
pub fn within<T: Send + 'static>(limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = send.send(f());
    });
    match receive.recv_timeout(limit) {
        Ok(answer) => answer,
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => panic!("no answer after {limit:?}"),
        Err(_) => panic!("the thread failed (its message is above)"),
    }
}

/// Symbols by name, made up as new names appear, so that two texts can be compared.
#[derive(Default)]
pub struct Names(HashMap<String, Sym>);

impl Names {
    fn sym(&mut self, name: &str) -> Sym {
        let next = Sym(self.0.len() as u32);
        *self.0.entry(name.to_string()).or_insert(next)
    }

    /// Parses infix text (as `bgl equations` prints it) into an expression.
    pub fn parse(&mut self, text: &str) -> Expr {
        let mut sources = Sources::new();
        let file = sources.add("expr", text);
        let ast =
            bgl::syntax::parse_expr(&sources, file).unwrap_or_else(|d| panic!("`{text}`: {d:?}"));
        self.lower(&ast)
    }

    fn lower(&mut self, e: &bgl::syntax::ast::Expr) -> Expr {
        match &e.kind {
            ExprKind::Number(v) => Expr::Num(*v),
            ExprKind::Name(path) => Expr::Sym(self.sym(&bgl::syntax::ast::dotted(path))),
            ExprKind::Neg(x) => -self.lower(x),
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (self.lower(a), self.lower(b));
                bgl::elaborate::binary(*op, a, b)
            }
            ExprKind::Call(f, args) => Expr::call(
                Func::from_name(&f.name).unwrap_or_else(|| panic!("unknown function {}", f.name)),
                args.iter().map(|a| self.lower(a)).collect(),
            ),
            other => panic!("`{other:?}` is not needed in test expressions"),
        }
    }

    /// Values for every symbol seen so far, from a fixed pseudo-random sequence in [0.5, 2).
    pub fn sample(&self, seed: u64) -> Vec<f64> {
        let mut x = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (0..self.0.len())
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                0.5 + 1.5 * ((x >> 11) as f64 / (1u64 << 53) as f64)
            })
            .collect()
    }
}

/// Asserts that two infix texts are the same rational function: they agree at 20 random
/// points (an identity test: two different rational functions agree at random points with
/// probability zero).
pub fn assert_same_function(got: &str, expected: &str) {
    let mut names = Names::default();
    let g = names.parse(got);
    let e = names.parse(expected);
    for seed in 0..20 {
        let values = names.sample(seed);
        let (a, b) = (g.eval(&values), e.eval(&values));
        assert!(
            (a - b).abs() <= 1e-11 * a.abs().max(b.abs()).max(1.0),
            "`{got}` = {a} but `{expected}` = {b}"
        );
    }
}

/// Stronger: the difference also simplifies to zero symbolically, so the two are the same
/// sum of the same terms, whatever their order.
pub fn assert_identical(got: &str, expected: &str) {
    assert_same_function(got, expected);
    let mut names = Names::default();
    let difference = simplify(&(names.parse(got) - names.parse(expected)));
    assert!(
        difference.is_zero(),
        "`{got}` and `{expected}` differ by {difference:?}"
    );
}

/// The largest difference between a column and a reference, relative to the reference's range.
pub fn relative_to_range(got: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(got.len(), reference.len(), "different numbers of points");
    let (lo, hi) = reference
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let range = (hi - lo).max(f64::MIN_POSITIVE);
    got.iter()
        .zip(reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / range
}

/// `x' = rate(x)` from `x0` by classical RK4 with step `h`, `steps` steps between outputs:
/// the value at each of `outputs` output times, the start included.
pub fn rk4(rate: impl Fn(f64) -> f64, x0: f64, h: f64, steps: usize, outputs: usize) -> Vec<f64> {
    let mut x = x0;
    let mut out = vec![x0];
    for _ in 1..outputs {
        for _ in 0..steps {
            let k1 = rate(x);
            let k2 = rate(x + h / 2.0 * k1);
            let k3 = rate(x + h / 2.0 * k2);
            let k4 = rate(x + h * k3);
            x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        out.push(x);
    }
    out
}

/// `x' = rate(t, x)` from `x(0) = x0` by classical RK4 with `steps` steps of `h`: the
/// value at the end.
pub fn rk4_in_time(rate: impl Fn(f64, f64) -> f64, x0: f64, h: f64, steps: usize) -> f64 {
    let mut x = x0;
    for k in 0..steps {
        let t = k as f64 * h;
        let k1 = rate(t, x);
        let k2 = rate(t + h / 2.0, x + h / 2.0 * k1);
        let k3 = rate(t + h / 2.0, x + h / 2.0 * k2);
        let k4 = rate(t + h, x + h * k3);
        x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    x
}

/// The same for a system `x' = rate(x)`: the state at each output time, the start included.
pub fn rk4_system(
    rate: impl Fn(&[f64]) -> Vec<f64>,
    x0: &[f64],
    h: f64,
    steps: usize,
    outputs: usize,
) -> Vec<Vec<f64>> {
    let along = |x: &[f64], k: &[f64], s: f64| -> Vec<f64> {
        x.iter().zip(k).map(|(x, k)| x + s * k).collect()
    };
    let mut x = x0.to_vec();
    let mut out = vec![x.clone()];
    for _ in 1..outputs {
        for _ in 0..steps {
            let k1 = rate(&x);
            let k2 = rate(&along(&x, &k1, h / 2.0));
            let k3 = rate(&along(&x, &k2, h / 2.0));
            let k4 = rate(&along(&x, &k3, h));
            for i in 0..x.len() {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        out.push(x.clone());
    }
    out
}

/// Whether a tool the test needs is missing where it must be there: in CI (`.ci/run`
/// sets `BGL_REQUIRE_TOOLS`; CI itself sets `CI`) a missing tool fails the test, elsewhere
/// the test says so and is skipped.
pub fn missing(what: &str) {
    assert!(
        std::env::var_os("BGL_REQUIRE_TOOLS").is_none() && std::env::var_os("CI").is_none(),
        "this test needs {what} (BGL_REQUIRE_TOOLS or CI is set)"
    );
    eprintln!("skipped: {what} is not installed");
}

/// Whether `program ARGS…` runs and succeeds (`cc --version`); see [`missing`].
pub fn have(program: &str, args: &[&str]) -> bool {
    let ok = std::process::Command::new(program)
        .args(args)
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        missing(program);
    }
    ok
}

/// The Python of the tests (`BGL_PYTHON`, the virtual environment `scripts/test` makes,
/// else `python3`) where it can import `module`; see [`missing`].
pub fn python_with(module: &str) -> Option<String> {
    let python = std::env::var("BGL_PYTHON").unwrap_or_else(|_| "python3".to_string());
    let ok = std::process::Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return Some(python);
    }
    missing(&format!("{python} with {module}"));
    None
}

/// The example models, as paths from the project's root.
pub fn example_files() -> Vec<String> {
    let mut found: Vec<String> = std::fs::read_dir(root().join("examples"))
        .expect("examples")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("bgl"))
        .filter_map(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .map(|n| format!("examples/{n}"))
        })
        .collect();
    found.sort();
    assert!(found.len() >= 5, "only {} examples", found.len());
    found
}

/// A capacitor (1e-3) charged from `5 sin(2π·50·t)` through a diode that conducts above
/// `drop` (10 Ω on), and with `wire` a resistor in series, which makes the diode's
/// effort an algebraic variable: the model's text. Output `v`, the capacitor's voltage.
pub fn crest_model(drop: f64, wire: Option<f64>) -> String {
    let (element, bond) = match wire {
        Some(r) => (format!("R wire(R = {r});"), " bond loop -> wire;"),
        None => (String::new(), ""),
    };
    format!(
        "model Crest\n\
           parameter Real U = 5; parameter Real fr = 50; parameter Real Ron = 10;\n\
           Se supply(e = U*sin(2*pi*fr*time));\n\
           R diode(f = if e > {drop} then (e - {drop})/Ron else 0);\n\
           {element}\n\
           C cap(C = 1e-3);\n\
           1 loop;\n\
           bond supply -> loop; bond loop -> diode; bond loop -> cap;{bond}\n\
           output Real v = cap.e;\n\
           experiment(stop = 1, interval = 0.5);\n\
         end Crest;\n"
    )
}

/// [`crest_model`]'s `v(stop)`: while the diode conducts, C dv/dt = (5 sin(2π·50·t) - v
/// - drop)/(10 + wire), by RK4 with 10⁶ steps a second (10⁷ agree to 3e-10).
pub fn crest_voltage(drop: f64, wire: f64, stop: f64) -> f64 {
    crest_voltage_from(5.0, drop, wire, stop)
}

/// The same from a supply of amplitude `u` (the model's `U`).
pub fn crest_voltage_from(u: f64, drop: f64, wire: f64, stop: f64) -> f64 {
    let rate = |t: f64, v: f64| {
        let e = u * (2.0 * std::f64::consts::PI * 50.0 * t).sin() - v;
        if e > drop {
            (e - drop) / (10.0 + wire) / 1e-3
        } else {
            0.0
        }
    };
    let steps = (stop * 1e6).round() as usize;
    rk4_in_time(rate, 0.0, stop / steps as f64, steps)
}

/// A tank (0.5 m², from a 2 m level, so q = 1 m³) fed at `Qin` (0 unless set) and drained
/// through an orifice (K = 4e7) and a pipe (R = 2e5) in series: the two resistances make
/// a nonlinear loop, so the model is a DAE. Output `Q`, the flow out.
pub const DRAIN: &str = include_str!("../data/models/drain.bgl");

/// [`DRAIN`]'s orifice and pipe: K, R, and the tank's pressure per volume ρ·g/A.
pub const DRAIN_K: f64 = 4e7;
pub const DRAIN_R: f64 = 2e5;
pub const DRAIN_STIFFNESS: f64 = 1000.0 * 9.81 / 0.5;

/// [`DRAIN`]'s flow out with the volume `q` in the tank: the root Q > 0 of
/// K·Q² + R·Q = ρ·g·q/A.
pub fn drain_outflow(q: f64) -> f64 {
    let (k, r) = (DRAIN_K, DRAIN_R);
    (-r + (r * r + 4.0 * k * DRAIN_STIFFNESS * q).sqrt()) / (2.0 * k)
}
