//! A new user's first models (issue 11): each answer is compared with an independent
//! result — an analytic solution or a quadrature written here — never with bgl's own.

use crate::common;

use bgl::diagnostics::code;
use bgl::pipeline::{self, SimulationOptions};
use bgl::solve::Solver;
use bgl::source::Sources;

/// `∫ F(τ) cos(ω (t − τ)) dτ` from 0 to `t`: the momentum of an undamped oscillator (mass
/// 1, stiffness ω²) driven from rest by `F`, by Simpson's rule on `steps` panels between
/// each pair of the force's `corners`, where it is smooth.
fn duhamel_momentum(
    force: impl Fn(f64) -> f64,
    corners: &[f64],
    omega: f64,
    t: f64,
    steps: usize,
) -> f64 {
    let g = |tau: f64| force(tau) * (omega * (t - tau)).cos();
    let mut ends: Vec<f64> = std::iter::once(0.0)
        .chain(corners.iter().copied().filter(|&c| c > 0.0 && c < t))
        .chain(std::iter::once(t))
        .collect();
    ends.dedup();
    let mut total = 0.0;
    for w in ends.windows(2) {
        let h = (w[1] - w[0]) / steps as f64;
        let mut sum = g(w[0]) + g(w[1]);
        for k in 1..steps {
            sum += g(w[0] + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        total += sum * h / 3.0;
    }
    total
}

/// The triangular pulse of the table: 0 until 0.5, up to 10 at 0.6, back to 0 at 0.7.
fn pulse(t: f64) -> f64 {
    if (0.5..0.6).contains(&t) {
        100.0 * (t - 0.5)
    } else if (0.6..0.7).contains(&t) {
        100.0 * (0.7 - t)
    } else {
        0.0
    }
}

const TABLE_SKIP: &str = "model TableSkip
  table pulse = [0, 0; 0.5, 0; 0.6, 10; 0.7, 0; 5, 0];
  Se push(e = interp(pulse, time));
  I mass(I = 1);  C spring(C = 1/100);  1 v;
  bond push -> v;  bond v -> mass;  bond v -> spring;
  experiment(stop = 2, interval = 0.01, tolerance = 1e-9);
end TableSkip;";

/// A table read in time is not stepped over: CVODE stops at its corners. Before, CVODE
/// took 5 steps and every state stayed 0.
#[test]
fn a_pulse_from_a_table_in_time_is_not_stepped_over() {
    let a = common::analyse_text("table_skip.bgl", TABLE_SKIP);
    for solver in [Solver::Cvode, Solver::Ida] {
        let t = common::simulate(
            &a,
            &SimulationOptions {
                solver,
                ..SimulationOptions::default()
            },
        );
        let p = t.column("mass.p").expect("mass.p");
        // Simpson's rule between the corners is exact to ~1e-10 here.
        let exact: Vec<f64> = t
            .times
            .iter()
            .map(|&time| duhamel_momentum(pulse, &[0.5, 0.6, 0.7], 10.0, time, 200))
            .collect();
        let peak = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(peak > 0.9, "the pulse must move the mass: peak {peak}");
        // Tolerance 1e-9 in the model; 1e-6 of the range leaves room for the quadrature.
        let error = common::relative_to_range(&p, &exact);
        assert!(error < 1e-6, "{solver:?}: {error:e} of range");
    }
}

/// A maximum step (`--max-step`, `experiment(maxStep = …)`) resolves an input that no
/// table announces: a narrow smooth bump.
#[test]
fn a_maximum_step_resolves_inputs_that_cannot_be_foreseen() {
    let text = "model Bump
      Se push(e = 10*exp(-((time - 0.55)/0.01)^2));
      I mass(I = 1);  C spring(C = 1/100);  1 v;
      bond push -> v;  bond v -> mass;  bond v -> spring;
      experiment(stop = 2, interval = 0.01, tolerance = 1e-8, maxStep = 0.005);
    end Bump;";
    let a = common::analyse_text("bump.bgl", text);
    let bump = |t: f64| 10.0 * (-((t - 0.55) / 0.01f64).powi(2)).exp();
    let t = common::simulate(&a, &SimulationOptions::default());
    assert_eq!(t.settings.max_step, Some(0.005));
    let p = t.column("mass.p").expect("mass.p");
    let exact: Vec<f64> = t
        .times
        .iter()
        .map(|&time| duhamel_momentum(bump, &[], 10.0, time, 20000))
        .collect();
    let error = common::relative_to_range(&p, &exact);
    assert!(error < 1e-5, "{error:e} of range");
    // The option overrides the model's setting, and a bad value is refused.
    let t = common::simulate(
        &a,
        &SimulationOptions {
            max_step: Some(0.001),
            ..SimulationOptions::default()
        },
    );
    assert_eq!(t.settings.max_step, Some(0.001));
    let bad = pipeline::simulate(
        &a,
        &SimulationOptions {
            max_step: Some(-1.0),
            ..SimulationOptions::default()
        },
    )
    .expect_err("a negative step is refused");
    assert_eq!(bad[0].code, code::USAGE);
}

/// `q' = t − √q` from an empty tank has `q = t²/4`; the law's slope is infinite at the
/// start, which once ended the run at t = 0.
#[test]
fn a_law_singular_at_the_start_starts() {
    for law in ["sqrt(e)", "sign(e)*sqrt(abs(e))"] {
        let text = format!(
            "model SqrtZero
              Sf inflow(f = time);  C tank(C = 1);  R orifice(f = {law});  0 node;
              bond inflow -> node;  bond node -> tank;  bond node -> orifice;
            end SqrtZero;"
        );
        let a = common::analyse_text("sqrt_zero.bgl", &text);
        // Default tolerances (1e-6): near the start q is below the absolute tolerance,
        // where the square root amplifies what the solver may leave: 1e-4 of the range.
        // Tight ones (1e-10, 1e-12): 1e-7.
        for (options, allowed) in [
            (SimulationOptions::default(), 1e-4),
            (common::tight(), 1e-7),
        ] {
            let t = common::simulate(&a, &options);
            let q = t.column("tank.q").expect("tank.q");
            let exact: Vec<f64> = t.times.iter().map(|t| t * t / 4.0).collect();
            let error = common::relative_to_range(&q, &exact);
            assert!(error < allowed, "{law}: {error:e} of range");
        }
    }
}

/// The same through the standard library's Orifice, where the loop stays implicit (IDA):
/// `q' = 1e-3 t − f`, `K f|f| = q/C` gives `q = a t²` with `2a + √(a C⁻¹/K) = 1e-3`.
#[test]
fn a_tank_drained_by_the_library_orifice_fills_as_derived() {
    let text = "model OrificeDrain
      import Hydraulic.*;
      Sf inflow(f = 1e-3*time);
      0 node;
      Accumulator tank(C = 1e-6);
      Orifice valve(K = 1e9);
      PressureSource ambient(P = 0);
      bond inflow -> node;  bond node -> tank.a;
      bond node -> valve.a;  bond valve.b -> ambient.a;
      experiment(stop = 1, interval = 0.01);
    end OrificeDrain;";
    let a = common::analyse_text("orifice_drain.bgl", text);
    assert!(
        a.equations.algebraic.is_empty(),
        "the orifice law is inverted"
    );
    // 2 s² + s·√(1e6/1e9) − 1e-3 = 0 for s = √a.
    let r = (1e6f64 / 1e9).sqrt();
    let s = (-r + (r * r + 8e-3).sqrt()) / 4.0;
    let t = common::simulate(&a, &common::tight());
    let q = t.column("tank.volume.q").expect("tank.volume.q");
    let exact: Vec<f64> = t.times.iter().map(|t| s * s * t * t).collect();
    let error = common::relative_to_range(&q, &exact);
    assert!(error < 1e-6, "{error:e} of range");
}

/// Start values on storage in derivative causality are honoured through the independent
/// state, or reported with a warning where they contradict it.
#[test]
fn start_values_in_derivative_causality_are_honoured_or_reported() {
    let model = |c1: &str| {
        format!(
            "model ParallelC
              C c1(C = 1{c1});  C c2(C = 2, q0 = 4);  R r(R = 1);  0 node;
              bond node -> c1;  bond node -> c2;  bond node -> r;
              experiment(stop = 1, interval = 0.25);
            end ParallelC;"
        )
    };
    // e = q1/C1 = q2/C2 at every instant: q2 = 4 means q1 = 2, and the total charge
    // 6 decays through R with time constant R (C1 + C2) = 3.
    let a = common::analyse_text("parallel_c.bgl", &model(""));
    let t = common::simulate(&a, &common::tight());
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    let q1 = t.column("c1.q").expect("c1.q");
    for (time, q1) in t.times.iter().zip(&q1) {
        let exact = 2.0 * (-time / 3.0).exp();
        assert!(
            (q1 - exact).abs() < 1e-8,
            "t = {time}: {q1} against {exact}"
        );
    }
    // Both given and contradicting: the independent one wins, and a warning says so.
    let a = common::analyse_text("parallel_c.bgl", &model(", q0 = 1"));
    let t = common::simulate(&a, &common::tight());
    let q1 = t.column("c1.q").expect("c1.q");
    assert_eq!(q1[0], 1.0);
    assert_eq!(t.warnings.len(), 1, "{:?}", t.warnings);
    let w = &t.warnings[0];
    assert_eq!(w.code, code::START_IGNORED);
    assert!(w.message.contains("c2.q"), "{}", w.message);
    assert!(w.help.as_deref().unwrap_or("").contains("c1.q"));

    // Rigidly coupled masses: p2 = m2/m1 p1; p0 on the second sets the pair's speed.
    let text = "model Coupled
      I m1(I = 1);  I m2(I = 3, p0 = 6);  R b(R = 2);  1 v;
      bond v -> m1;  bond v -> m2;  bond v -> b;
      experiment(stop = 1, interval = 0.25);
    end Coupled;";
    let a = common::analyse_text("coupled.bgl", text);
    let t = common::simulate(&a, &common::tight());
    let name = &t.names[0];
    let p = t.column(name).expect("the state");
    // Speed 2 at the start, decaying with time constant (m1 + m2)/b = 2.
    let mass = if name == "m1.p" { 1.0 } else { 3.0 };
    for (time, p) in t.times.iter().zip(&p) {
        let v = 2.0 * (-time / 2.0).exp();
        assert!((p / mass - v).abs() < 1e-8, "t = {time}: {p} for {name}");
    }
}

/// `-v` counts the whole run, not what came after the last event: a longer run of the
/// bouncing rope cannot take fewer steps.
#[test]
fn solver_counters_cover_the_whole_run() {
    let a = common::analyse("examples/bouncing_rope.bgl");
    let steps = |stop: f64| {
        let t = common::simulate(
            &a,
            &SimulationOptions {
                stop: Some(stop),
                ..SimulationOptions::default()
            },
        );
        t.stats
    };
    let mut last = steps(0.2);
    for stop in [0.45, 0.46, 1.0, 2.0, 3.0] {
        let now = steps(stop);
        assert!(
            now.steps >= last.steps && now.rhs_evals >= last.rhs_evals,
            "to {stop}: {now:?} after {last:?}"
        );
        last = now;
    }
}

/// Modelica's mathematical functions, against Rust's own.
#[test]
fn the_built_in_functions_are_modelicas() {
    type Call = (&'static str, fn(f64) -> f64);
    let calls: [Call; 17] = [
        ("tanh(X)", f64::tanh),
        ("sinh(X)", f64::sinh),
        ("cosh(X)", f64::cosh),
        ("asinh(X)", f64::asinh),
        ("acosh(1 + X)", |x| (1.0 + x).acosh()),
        ("atanh(X/4)", |x| (x / 4.0).atanh()),
        ("log10(1 + X)", |x| (1.0 + x).log10()),
        ("floor(3*X)", |x| (3.0 * x).floor()),
        ("ceil(3*X)", |x| (3.0 * x).ceil()),
        ("integer(-3*X)", |x| (-3.0 * x).floor()),
        ("pow(1 + X, 2.5)", |x| (1.0 + x).powf(2.5)),
        ("hypot(X, 2)", |x| x.hypot(2.0)),
        ("mod(7*X - 1, 0.3)", |x| (7.0 * x - 1.0).rem_euclid(0.3)),
        ("mod(7*X - 1, -0.3)", |x| {
            let (a, b) = (7.0 * x - 1.0, -0.3f64);
            a - (a / b).floor() * b
        }),
        ("rem(1 - 7*X, 0.3)", |x| (1.0 - 7.0 * x) % 0.3),
        ("div(1 - 7*X, 0.3)", |x| ((1.0 - 7.0 * x) / 0.3).trunc()),
        ("min(X, 0.4) + max(X, 0.4)", |x| x.min(0.4) + x.max(0.4)),
    ];
    let outputs: String = calls
        .iter()
        .enumerate()
        .map(|(k, (call, _))| format!("output Real y{k} = {};\n", call.replace('X', "time")))
        .collect();
    let text = format!(
        "model Functions
          Se s(e = 1); I m(I = 1); bond s -> m;
          {outputs}
          experiment(stop = 0.9, interval = 0.0625);
        end Functions;"
    );
    let a = common::analyse_text("functions.bgl", &text);
    let t = common::simulate(&a, &SimulationOptions::default());
    for (k, (call, f)) in calls.iter().enumerate() {
        let y = t.column(&format!("y{k}")).expect("output");
        for (time, y) in t.times.iter().zip(&y) {
            let exact = f(*time);
            assert!(
                (y - exact).abs() <= 1e-12 * exact.abs().max(1.0),
                "{call} at {time}: {y} against {exact}"
            );
        }
    }
}

/// An unknown function's help lists the functions there are.
#[test]
fn an_unknown_function_lists_the_known_ones() {
    let mut sources = Sources::new();
    let d = pipeline::analyse(
        &mut sources,
        "f.bgl",
        "model F Se s(e = tanhh(time)); I m(I = 1); bond s -> m; end F;",
    )
    .expect_err("unknown function");
    assert_eq!(d[0].code, code::BAD_CALL);
    let help = d[0].help.clone().unwrap_or_default();
    assert!(help.contains("did you mean `tanh`?"), "{help}");
    for f in ["sinh", "log10", "floor", "hypot", "mod", "interp"] {
        assert!(help.contains(f), "{f} missing from: {help}");
    }
}

/// `der(m.p)` is the force on the mass, `der(c.q)` the flow into the spring: against
/// central differences of the simulated states.
#[test]
fn der_of_a_state_is_its_rate() {
    let text = "model Der
      Se push(e = sin(3*time));  I mass(I = 2);  C spring(C = 1/50);  R b(R = 0.5);  1 v;
      bond push -> v;  bond v -> mass;  bond v -> spring;  bond v -> b;
      output Real force = der(mass.p);
      output Real rate = der(spring.q);
      experiment(stop = 2, interval = 0.001);
    end Der;";
    let a = common::analyse_text("der.bgl", text);
    let t = common::simulate(&a, &common::tight());
    let dt = 0.001;
    for (state, rate) in [("mass.p", "force"), ("spring.q", "rate")] {
        let x = t.column(state).expect("state");
        let r = t.column(rate).expect("output");
        let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 1..x.len() - 1 {
            let central = (x[k + 1] - x[k - 1]) / (2.0 * dt);
            // Central differences are O(dt²): 1e-5 of the rate's scale.
            assert!(
                (central - r[k]).abs() < 1e-5 * scale,
                "{rate} at {}: {} against {central}",
                t.times[k],
                r[k]
            );
        }
    }
    // A declared state's rate is its equation's right-hand side: y = der(x) = -e^-t.
    let d = common::analyse_text(
        "d.bgl",
        "model D state Real x(start = 1); der(x) = -x; output Real y = der(x);
         Se s(e = 1); I m(I = 1); bond s -> m; experiment(stop = 1, interval = 0.25); end D;",
    );
    let t = common::simulate(&d, &common::tight());
    let y = t.column("y").expect("y");
    for (time, y) in t.times.iter().zip(y) {
        assert!((y + (-time).exp()).abs() < 1e-8, "y at {time}: {y}");
    }
}

/// `equations --format json` gives every free name of a DAE a value, those used only in
/// residuals and outputs included.
#[test]
fn json_equations_of_a_dae_value_every_parameter() {
    let a = common::analyse("examples/diode.bgl");
    assert!(
        !a.equations.algebraic.is_empty(),
        "the diode model is a DAE"
    );
    let values = a.model.constant_values(&[]).expect("values");
    let json = bgl::report::equations_json(&a, bgl::equations::Style::Element, &values);
    let parameters = json["parameters"].as_object().expect("parameters");
    let mut texts: Vec<String> = Vec::new();
    for key in ["equations", "algebraic", "outputs"] {
        for item in json[key].as_array().expect("array") {
            for field in ["rhs", "residual", "expr"] {
                if let Some(s) = item[field].as_str() {
                    texts.push(s.to_string());
                }
            }
        }
    }
    for p in &a.model.parameters {
        let used = texts.iter().any(|t| {
            t.split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '.'))
                .any(|w| w == p.name)
        });
        if used {
            assert!(
                parameters.contains_key(&p.name),
                "`{}` has no value",
                p.name
            );
        }
    }
}

/// Reads the items on standard input with sympy: each must parse, use only the JSON's
/// identifiers, and (where a point is given) evaluate there.
const SYMPY_CHECK: &str = r#"
import json, math, sys
import sympy
results = []
for model in json.load(sys.stdin):
    ids = set(model["ids"])
    out = []
    for item in model["items"]:
        e = sympy.sympify(item["text"])
        unknown = {str(s) for s in e.free_symbols} - ids
        if unknown:
            sys.exit(f"{model['file']}: unknown symbols {sorted(unknown)} in {item['text']}")
        if item["point"] is None:
            out.append(None)
            continue
        v = e.subs({sympy.Symbol(k): sympy.Float(x, 30) for k, x in item["point"].items()})
        v = complex(sympy.N(v, 20))
        out.append(None if v.imag != 0 or math.isnan(v.real) else v.real)
    results.append(out)
print(json.dumps(results))
"#;

/// Every example's equations, as JSON, read by sympy: names with dots and names sympy
/// has for itself (`E`, `I`, `S`, `Re`) are safe, and in the model's names every
/// right-hand side, residual and output evaluates to what bgl evaluates at a point.
#[test]
fn every_example_s_json_reads_in_sympy() {
    let Some(python) = common::python_with("sympy") else {
        return;
    };
    let examples = common::example_files();
    // Names that sympy takes for its own, and a dotted one.
    let clash = "model Clash
      parameter Real E = 2; parameter Real I = 3; parameter Real S = 5; parameter Real Re = 7;
      parameter Real N = 11;
      Se src(e = E*sin(time)); I m(I = I); C c(C = 1/S); R r(R = Re + N); 1 j;
      bond src -> j; bond j -> m; bond j -> c; bond j -> r;
    end Clash;";
    let mut models: Vec<(String, String)> = examples
        .iter()
        .map(|p| (p.clone(), common::read(p)))
        .collect();
    models.push(("clash.bgl".to_string(), clash.to_string()));
    // Every model in both styles, read by one run of Python.
    let mut batch = Vec::new();
    let mut expectations = Vec::new();
    for (file, text) in models {
        let a = common::analyse_text(&file, &text);
        let eqs = &a.equations;
        let values = a.model.constant_values(&[]).expect("values");
        for style in [bgl::equations::Style::Element, bgl::equations::Style::Campg] {
            let json = bgl::report::equations_json(&a, style, &values);
            // Identifier to name; in the model's own names each name has one.
            let identifiers = json["identifiers"].as_object().expect("identifiers");
            let ids: Vec<String> = identifiers.keys().cloned().collect();
            let id_of: std::collections::HashMap<&str, &str> = identifiers
                .iter()
                .map(|(id, name)| (name.as_str().expect("name"), id.as_str()))
                .collect();
            // A point: states off their start, algebraic variables at 0.2, time 0.3.
            let mut at = values.clone();
            at.resize(eqs.symbols.len(), f64::NAN);
            for (k, s) in eqs.states.iter().enumerate() {
                at[s.sym.0 as usize] = 0.1 * (k + 1) as f64;
            }
            for alg in &eqs.algebraic {
                at[alg.sym.0 as usize] = 0.2;
            }
            at[a.model.time.0 as usize] = 0.3;
            let point: serde_json::Map<String, serde_json::Value> = (0..eqs.symbols.len())
                .map(|i| bgl::symbolic::Sym(i as u32))
                .filter(|s| at[s.0 as usize].is_finite())
                .filter_map(|s| {
                    let name = bgl::equations::naming_of(&a.model, &eqs.symbols, style, s);
                    let id = id_of.get(name.as_str())?;
                    Some((id.to_string(), serde_json::json!(at[s.0 as usize])))
                })
                .collect();
            let element = style == bgl::equations::Style::Element;
            let mut items = Vec::new();
            let mut expected = Vec::new();
            let exprs = eqs
                .rhs_full
                .iter()
                .chain(eqs.algebraic.iter().map(|alg| &alg.residual))
                .chain(&eqs.outputs);
            let texts = ["equations", "algebraic", "outputs"]
                .into_iter()
                .flat_map(|k| json[k].as_array().expect("array").clone());
            for (e, item) in exprs.zip(texts) {
                let text = item["sympy"].as_str().expect("sympy text").to_string();
                // Tables are undefined functions in sympy: parsed, not evaluated.
                let numeric = element && !text.contains("interp_");
                items.push(serde_json::json!({
                    "text": text,
                    "point": if numeric { serde_json::Value::Object(point.clone()) } else { serde_json::Value::Null },
                }));
                expected.push(numeric.then(|| e.eval(&at)));
            }
            batch.push(serde_json::json!({"file": file, "ids": ids, "items": items}));
            expectations.push((format!("{file} ({style:?})"), expected, items));
        }
    }
    let mut child = std::process::Command::new(&python)
        .args(["-c", SYMPY_CHECK])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("python runs");
    use std::io::Write;
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(serde_json::Value::Array(batch).to_string().as_bytes())
        .expect("write");
    let out = child.wait_with_output().expect("python ends");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: Vec<Vec<Option<f64>>> = serde_json::from_slice(&out.stdout).expect("sympy's numbers");
    let mut compared = 0;
    for ((what, expected, items), got) in expectations.iter().zip(&got) {
        for (k, (g, e)) in got.iter().zip(expected).enumerate() {
            if let Some(e) = e.filter(|e| !e.is_finite()) {
                assert!(g.is_none(), "{what}: item {k}: sympy {g:?}, bgl {e}");
                continue;
            }
            if let (Some(g), Some(e)) = (g, e) {
                compared += 1;
                // sympy evaluates in 30 digits, bgl in f64: rounding apart.
                assert!(
                    (g - e).abs() <= 1e-9 * e.abs().max(1.0),
                    "{what}: item {k} `{}`: sympy {g}, bgl {e}",
                    items[k]["text"]
                );
            }
        }
    }
    assert!(compared > 100, "only {compared} values compared");
}

/// A nonlinear compliance beside a linear one, in either order of declaration: the
/// nonlinear one takes integral causality, and both orders give the same trajectory, the
/// hand-derived `(2 + 3 q²) q' = −(q + q³)/R` integrated by RK4.
#[test]
fn causality_does_not_depend_on_the_order_of_declaration() {
    let model = |first: &str, second: &str| {
        format!(
            "model Parallel
              {first}  {second}  R r(R = 2);  0 node;
              bond node -> soft;  bond node -> lin;  bond node -> r;
              experiment(stop = 2, interval = 0.05);
            end Parallel;"
        )
    };
    let soft = "C soft(e = q + q^3, q0 = 1);";
    let lin = "C lin(C = 1);";
    let rate = |q: f64| -(q + q.powi(3)) / 2.0 / (2.0 + 3.0 * q * q);
    let reference = common::rk4(rate, 1.0, 1e-4, 500, 41);
    for (a, b) in [(soft, lin), (lin, soft)] {
        let analysis = common::analyse_text("parallel.bgl", &model(a, b));
        let t = common::simulate(&analysis, &common::tight());
        let soft_q = t.column("soft.q").expect("soft.q is the state");
        let error = common::relative_to_range(&soft_q, &reference);
        assert!(error < 1e-7, "{a} {b}: {error:e} of range");
    }
}

/// An open tank fed at a constant flow: the level rises as Q t / A.
#[test]
fn an_open_tank_reports_its_level() {
    let text = "model Fill
      import Hydraulic.*;
      FlowSource pump(Q = 2e-3);  OpenTank tank(A = 0.5, level0 = 0.1);
      bond pump.a -> tank.a;
      experiment(stop = 10, interval = 1);
    end Fill;";
    let a = common::analyse_text("fill.bgl", text);
    let t = common::simulate(&a, &common::tight());
    let level = t.column("tank.level").expect("level");
    for (time, l) in t.times.iter().zip(&level) {
        let exact = 0.1 + 2e-3 * time / 0.5;
        assert!((l - exact).abs() < 1e-10, "t = {time}: {l} against {exact}");
    }
}

/// A position source is a flow source at the rate of the position: `der(…)` of an input
/// in time, from a formula or a table, integrates back to the position.
#[test]
fn a_position_source_from_der_of_an_input() {
    for (law, position) in [
        (
            "der(0.01*sin(20*time))",
            Box::new(|t: f64| 0.01 * (20.0 * t).sin()) as Box<dyn Fn(f64) -> f64>,
        ),
        (
            "der(interp(profile, time))",
            Box::new(|t: f64| {
                if t < 1.0 {
                    0.5 * t
                } else if t < 2.0 {
                    0.5
                } else if t < 3.0 {
                    0.5 * (3.0 - t)
                } else {
                    0.0
                }
            }),
        ),
    ] {
        let text = format!(
            "model Shaker
              table profile = [0, 0; 1, 0.5; 2, 0.5; 3, 0; 4, 0];
              Sf base(f = {law});  C spring(C = 1);  0 n;
              bond base -> n;  bond n -> spring;
              experiment(stop = 4, interval = 0.05);
            end Shaker;"
        );
        let a = common::analyse_text("shaker.bgl", &text);
        let t = common::simulate(&a, &common::tight());
        let q = t.column("spring.q").expect("q");
        let exact: Vec<f64> = t.times.iter().map(|&time| position(time)).collect();
        // A pure quadrature over 13 periods gathers the local errors of every step:
        // 1e-7 of the range at rtol 1e-10.
        let error = common::relative_to_range(&q, &exact);
        assert!(error < 1e-7, "{law}: {error:e} of range");
    }
}

/// A table with an input given twice holds a step: a force of 5 from t = 1 on.
#[test]
fn a_table_can_hold_a_step() {
    let text = "model Step
      table force = [0, 0; 1, 0; 1, 5; 3, 5];
      Se push(e = interp(force, time));  I m(I = 1);
      bond push -> m;
      experiment(stop = 3, interval = 0.25);
    end Step;";
    let a = common::analyse_text("step.bgl", text);
    let t = common::simulate(&a, &common::tight());
    let p = t.column("m.p").expect("p");
    for (time, p) in t.times.iter().zip(&p) {
        let exact = 5.0 * (time - 1.0).max(0.0);
        assert!((p - exact).abs() < 1e-8, "t = {time}: {p} against {exact}");
    }
    let mut sources = Sources::new();
    let d = pipeline::analyse(
        &mut sources,
        "three.bgl",
        "model T table f = [0, 0; 1, 0; 1, 5; 1, 7]; Se s(e = interp(f, time)); I m(I = 1);
         bond s -> m; end T;",
    )
    .expect_err("an input three times");
    assert_eq!(d[0].code, code::BAD_TABLE);
}

/// Two independent groups of storage in derivative causality are reported apart.
#[test]
fn independent_derivative_groups_are_apart() {
    let a = common::analyse_text(
        "groups.bgl",
        "model TwoGroups
          C c1(C = 1);  C c2(C = 2);  R r(R = 1);  0 n1;
          bond n1 -> c1;  bond n1 -> c2;  bond n1 -> r;
          I m1(I = 1);  I m2(I = 3);  R b(R = 2);  1 v;
          bond v -> m1;  bond v -> m2;  bond v -> b;
        end TwoGroups;",
    );
    assert_eq!(a.equations.dependent.len(), 2);
    assert_eq!(a.equations.loops.len(), 2, "{:?}", a.equations.loops);
}

/// A pump fills an open tank that drains through an orifice (`examples/pump_tank.bgl`):
/// V' = D w − √(ρ g V/(A K)), by RK4, and its steady level K (D w)²/(ρ g).
#[test]
fn a_pump_fills_a_tank_that_drains_through_an_orifice() {
    let a = common::analyse("examples/pump_tank.bgl");
    let t = common::simulate(&a, &common::tight());
    let level = t.column("level").expect("level");
    let (q, rho, g, area, k) = (100.0 * 1e-5, 1000.0, 9.81, 0.5, 1e7);
    let rate = |v: f64| q - (rho * g * v.max(0.0) / (area * k)).sqrt();
    let reference: Vec<f64> = common::rk4(rate, 0.0, 1e-4, 1000, t.times.len())
        .iter()
        .map(|v| v / area)
        .collect();
    // RK4 at 1e-4 meets the square root's infinite slope at the empty start: 1e-5.
    let error = common::relative_to_range(&level, &reference);
    assert!(error < 1e-5, "{error:e} of range");
    // Linearised about it the level settles with a time constant of about 1 s: after
    // 20 s it is within e^-20 ≈ 2e-9 of it, so 1e-7.
    let steady = k * q * q / (rho * g);
    let last = *level.last().expect("rows");
    assert!(
        (last - steady).abs() < 1e-7 * steady,
        "{last} against {steady}"
    );
}

/// A crank (inertia J, driven by a unit torque) and a slider (mass M, damped by R) joined
/// by the linkage's modulus m = r·sin θ. Whichever is declared first, the slider is the
/// dependent inertia (p_s = M·m·ω, a product), never the crank (ω = v/m, which divides by
/// zero at every dead centre and before gave a different, wrong, answer without a word).
fn crank_slider(slider_first: bool) -> String {
    let (crank, slider) = ("I crank(I = 0.01);", "I slider(I = 2);");
    let (a, b) = if slider_first {
        (slider, crank)
    } else {
        (crank, slider)
    };
    format!(
        "model CrankSlider
  parameter Real r = 0.1;
  state Real theta(start = 0.3);
  Se motor(e = 1);
  {a}  {b}
  1 w;  MTF link(m = r*sin(theta));  1 v;  R friction(R = 0.5);
  bond motor -> w;  bond w -> crank;  bond w -> link;  bond link -> v;
  bond v -> slider;  bond v -> friction;
  der(theta) = crank.f;
  experiment(stop = 3, interval = 0.01);
end CrankSlider;"
    )
}

/// Against Lagrange's equation, written here and integrated by RK4 (h = 2.5e-5):
/// (J + M m²) ω' + M m m' ω² = τ − R m² ω, θ' = ω, m = r sin θ, m' = r cos θ.
/// Tolerance 1e-6 of each range: RK4 agrees with itself at h = 1e-4 to 1e-9; bgl at
/// rtol 1e-12 (at 1e-10 its global error is 4e-6 of range: the crank turns thirty times,
/// and each pass of a dead centre amplifies the phase error).
#[test]
fn a_crank_slider_never_divides_by_its_moment_arm_whatever_the_order() {
    let (j, m_s, r, damping) = (0.01, 2.0, 0.1, 0.5);
    let rate = |x: &[f64]| {
        let (theta, omega) = (x[0], x[1]);
        let (m, dm) = (r * theta.sin(), r * theta.cos());
        let accel =
            (1.0 - damping * m * m * omega - m_s * m * dm * omega * omega) / (j + m_s * m * m);
        vec![omega, accel]
    };
    let reference = common::rk4_system(rate, &[0.3, 0.0], 2.5e-5, 400, 301);
    let theta: Vec<f64> = reference.iter().map(|x| x[0]).collect();
    let momentum: Vec<f64> = reference.iter().map(|x| j * x[1]).collect();
    for slider_first in [false, true] {
        let a = common::analyse_text("crank.bgl", &crank_slider(slider_first));
        let dependent: Vec<&str> = a
            .equations
            .dependent
            .iter()
            .map(|(n, _, _)| a.model.graph.node(*n).name.as_str())
            .collect();
        assert_eq!(dependent, ["slider"], "slider first: {slider_first}");
        assert!(a.warnings.is_empty(), "{:?}", a.warnings);
        let options = SimulationOptions {
            rtol: Some(1e-12),
            atol: Some(1e-14),
            ..SimulationOptions::default()
        };
        let run = common::simulate(&a, &options);
        let got_theta = run.column("theta").expect("theta");
        let got_p = run.column("crank.p").expect("crank.p");
        assert!(common::relative_to_range(&got_theta, &theta) < 1e-6);
        assert!(common::relative_to_range(&got_p, &momentum) < 1e-6);
    }
}

/// Where no choice of causality avoids it — a flow source fixes an inertia through a
/// modulus that passes through zero — the division is said, with the element's span.
#[test]
fn a_divisor_that_can_vanish_is_warned_of() {
    let a = common::analyse_text(
        "fixed.bgl",
        "model Fixed
  state Real theta(start = 1);
  Sf drive(f = 1);  I mass(I = 1);  1 a;  1 b;  MTF link(m = sin(theta));
  bond a -> mass;  bond a -> link;  bond link -> b;  bond drive -> b;
  der(theta) = 1;
end Fixed;",
    );
    let w: Vec<_> = a
        .warnings
        .iter()
        .filter(|w| w.code == code::VANISHING_DIVISOR)
        .collect();
    assert_eq!(w.len(), 1, "{:?}", a.warnings);
    assert!(w[0].message.contains("`sin(theta)`"), "{}", w[0].message);
    assert!(w[0].message.contains("`mass`"), "{}", w[0].message);
    // A divisor that cannot vanish is not warned of: the modulus 2 + sin θ.
    let safe = common::analyse_text(
        "safe.bgl",
        "model Safe
  state Real theta(start = 1);
  Sf drive(f = 1);  I mass(I = 1);  1 a;  1 b;  MTF link(m = 2 + sin(theta)^2);
  bond a -> mass;  bond a -> link;  bond link -> b;  bond drive -> b;
  der(theta) = 1;
end Safe;",
    );
    assert!(safe.warnings.is_empty(), "{:?}", safe.warnings);
}

/// A road height written inside the tyre's law (`C tyre(e = k*(q - road))`) is an input
/// that linear analysis sees, once it is declared as one (`input Real road = …;`): B has
/// its column, k for the body's momentum, and the transfer function to the height is
/// ω²/(s² + ω²), ω² = k/m. The run follows the analytic response to a sine road from
/// rest: x = A ω²/(ω² − Ω²) (sin Ωt − (Ω/ω) sin ωt).
#[test]
fn an_input_written_inside_a_law_is_an_input_of_the_linear_model() {
    let text = "model Road
  parameter Real k = 100, m = 2;
  input Real road = 0.05*sin(2*time) \"road height [m]\";
  I body(I = m);  C tyre(e = k*(q - road));  1 v;
  bond v -> body;  bond v -> tyre;
  output Real height = tyre.q;
  experiment(stop = 5, interval = 0.01);
end Road;";
    let mut session = bgl::Session::new();
    session.load_text("road.bgl", text).expect("analyses");
    let (lin, num) = session
        .linearise(
            &bgl::analysis::OperatingPoint::Start,
            bgl::equations::Style::Element,
        )
        .expect("linear");
    assert_eq!(lin.inputs, ["road"]);
    let body = lin
        .states
        .iter()
        .position(|s| s == "body.p")
        .expect("body.p");
    let tyre = lin
        .states
        .iter()
        .position(|s| s == "tyre.q")
        .expect("tyre.q");
    assert_eq!(num.b[(body, 0)], 100.0);
    assert_eq!(num.b[(tyre, 0)], 0.0);
    let run = session.simulate(&common::tight()).expect("runs");
    let x = run.column("height").expect("height");
    let (amplitude, omega, forcing) = (0.05, 50f64.sqrt(), 2.0);
    let exact: Vec<f64> = run
        .times
        .iter()
        .map(|t| {
            amplitude * omega * omega / (omega * omega - forcing * forcing)
                * ((forcing * t).sin() - forcing / omega * (omega * t).sin())
        })
        .collect();
    assert!(common::relative_to_range(&x, &exact) < 1e-7);
}

/// `der(road)` of a named input is the rate of its expression: a shaker that moves the
/// spring's end as `road` does leaves the spring stretched by exactly `road` (from 0).
#[test]
fn der_of_a_named_input_is_its_rate() {
    let a = common::analyse_text(
        "shaker.bgl",
        "model Shaker
  input Real road = 0.01*sin(20*time);
  Sf shaker(f = der(road));  C spring(C = 0.001);  R damper(R = 10);  1 j;
  bond shaker -> j;  bond j -> spring;  bond j -> damper;
  experiment(stop = 1, interval = 0.01);
end Shaker;",
    );
    let run = common::simulate(&a, &common::tight());
    let q = run.column("spring.q").expect("spring.q");
    let exact: Vec<f64> = run.times.iter().map(|t| 0.01 * (20.0 * t).sin()).collect();
    assert!(common::relative_to_range(&q, &exact) < 1e-8);
}

/// `der(x)` of a declared state is the right-hand side of its `der(x) = …`, as in
/// Modelica, wherever it is read: in an output, in a source's law, inside a component
/// and from outside it. An oscillator written as two declared states, x' = v and
/// v' = −4x from x = 1, has x = cos 2t and der(v) = −4 cos 2t; a mass pushed by der(v)
/// from rest has the momentum v = −2 sin 2t. Bound: 1e-7 at rtol 1e-10, a thousand times
/// the solver's error on these smooth signals.
#[test]
fn the_rate_of_a_declared_state_is_its_equation() {
    let a = common::analyse_text(
        "rates.bgl",
        "component Osc
           port a;
           state Real x(start = 1), v(start = 0);
           der(x) = v;
           der(v) = -4*x;
           output Real acc = der(v);
           Se push(e = der(v));
           bond push -> a;
         end Osc;
         model Rates
           Osc o;
           I m(I = 1);
           bond o.a -> m;
           output Real outside = der(o.v);
           experiment(stop = 2, interval = 0.1);
         end Rates;",
    );
    let t = common::simulate(&a, &common::tight());
    let column = |name: &str| t.column(name).unwrap_or_else(|| panic!("{name}"));
    let (acc, outside, p) = (column("o.acc"), column("outside"), column("m.p"));
    for (k, &time) in t.times.iter().enumerate() {
        let (rate, momentum) = (-4.0 * (2.0 * time).cos(), -2.0 * (2.0 * time).sin());
        assert!((acc[k] - rate).abs() < 1e-7, "o.acc at {time}: {}", acc[k]);
        assert!((outside[k] - rate).abs() < 1e-7, "outside at {time}");
        assert!((p[k] - momentum).abs() < 1e-7, "m.p at {time}: {}", p[k]);
    }
}

/// Modelica's way of writing a state and the run's settings is read as bgl's own:
/// `Real x(start = 2);` is `state Real x(start = 2);`, and `annotation(experiment(StartTime
/// = …, StopTime = …, Interval = …, Tolerance = …))` is `experiment(start = …, …)`. The
/// decay x' = −x/2 from 2 gives 2 e^(−t/2) at each of the 0.25 s rows from 1 to 3 (bound
/// 1e-7 at the tolerance asked for, 1e-10).
#[test]
fn modelica_declarations_and_settings_read_as_bgl_s() {
    let a = common::analyse_text(
        "modelica.bgl",
        "model Decay
           parameter Real tau = 2;
           Real x(start = 2);
           der(x) = -x/tau;
           annotation(experiment(StartTime = 1, StopTime = 3, Interval = 0.25, Tolerance = 1e-10));
         end Decay;",
    );
    let t = common::simulate(&a, &SimulationOptions::default());
    assert_eq!(t.settings.rtol, 1e-10);
    assert_eq!(t.times.len(), 9, "{:?}", t.times);
    let x = t.column("x").expect("x");
    for (k, &time) in t.times.iter().enumerate() {
        assert!((time - (1.0 + 0.25 * k as f64)).abs() < 1e-12, "{time}");
        let want = 2.0 * (-(time - 1.0) / 2.0).exp();
        assert!(
            (x[k] - want).abs() < 1e-7,
            "x at {time}: {} against {want}",
            x[k]
        );
    }
}

/// Declared states whose equations read each other's rates in a chain of 20,000 are
/// refused at the nesting bound (E0208), each rate put in once: before, every statement
/// put in the whole chain below it again and `check` did not return in minutes.
#[test]
fn a_long_chain_of_declared_rates_is_refused_quickly() {
    let mut text = String::from("model Deep\n");
    for k in 0..20_000 {
        text.push_str(&format!(
            "state Real x{k}(start = 0); der(x{k}) = der(x{});\n",
            k + 1
        ));
    }
    text.push_str("state Real x20000(start = 0); der(x20000) = 1;\nend Deep;\n");
    let d = common::within(std::time::Duration::from_secs(60), move || {
        let mut sources = Sources::new();
        pipeline::analyse(&mut sources, "deep.bgl", &text).expect_err("too deep")
    });
    assert!(d.iter().all(|d| d.code == code::BAD_CALL), "{:?}", d[0]);
    assert!(
        d[0].message.contains("nested more than"),
        "{}",
        d[0].message
    );
}
