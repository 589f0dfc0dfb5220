//! Properties over random models (proptest): random linear bond graphs give the state
//! derivatives that an independent, causality-free derivation gives — every junction and
//! element equation of every bond solved as one linear system.

use bgl::pipeline::{self, SimulationOptions};
use bgl::source::Sources;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// One element hung on a junction: its kind, its parameter, and whether its bond points
/// into it.
#[derive(Clone, Debug)]
struct Part {
    kind: usize,
    value: f64,
    inward: bool,
}

/// A tree of junctions (junction k hangs on junction `parent[k]`, with the bond's
/// direction and a transformer between them or not) and the parts on each.
#[derive(Clone, Debug)]
struct Graph {
    zero: Vec<bool>,
    parent: Vec<(usize, bool, Option<f64>)>,
    parts: Vec<Vec<Part>>,
}

const KINDS: [&str; 5] = ["Se", "Sf", "R", "C", "I"];

fn graph() -> impl Strategy<Value = Graph> {
    (1usize..5).prop_flat_map(|n| {
        let part = (0usize..5, 0.5f64..2.0, any::<bool>()).prop_map(|(kind, value, inward)| Part {
            kind,
            value,
            inward,
        });
        (
            prop::collection::vec(any::<bool>(), n),
            prop::collection::vec(
                (any::<usize>(), any::<bool>(), prop::option::of(0.5f64..2.0)),
                n,
            ),
            prop::collection::vec(prop::collection::vec(part, 1..4), n),
        )
            .prop_map(move |(zero, parent, parts)| Graph {
                zero,
                parent: parent
                    .into_iter()
                    .enumerate()
                    .map(|(k, (p, d, tf))| (if k == 0 { 0 } else { p % k }, d, tf))
                    .collect(),
                parts,
            })
    })
}

/// The bond from junction `k`'s parent to it, or back: its ends' names.
fn edge(g: &Graph, k: usize) -> (String, String) {
    let (p, down, _) = g.parent[k];
    if down {
        (format!("j{p}"), format!("j{k}"))
    } else {
        (format!("j{k}"), format!("j{p}"))
    }
}

/// The model's text, and its bonds as (from node, to node) over nodes named in order:
/// junctions `j0…`, transformers `t1…`, parts `p0_0…`.
fn model(g: &Graph) -> String {
    let mut text = String::from("model Random\n");
    let mut bonds = String::new();
    for (k, zero) in g.zero.iter().enumerate() {
        text.push_str(&format!("  {} j{k};\n", if *zero { 0 } else { 1 }));
        if k > 0 {
            let ((a, b), tf) = (edge(g, k), g.parent[k].2);
            match tf {
                Some(n) => {
                    text.push_str(&format!("  TF t{k}(n = {n});\n"));
                    bonds.push_str(&format!("  bond {a} -> t{k};  bond t{k} -> {b};\n"));
                }
                None => bonds.push_str(&format!("  bond {a} -> {b};\n")),
            }
        }
        for (i, part) in g.parts[k].iter().enumerate() {
            let name = format!("p{k}_{i}");
            let law = match part.kind {
                0 => format!("e = {}", part.value),
                1 => format!("f = {}", part.value),
                2 => format!("R = {}", part.value),
                3 => format!("C = {}", part.value),
                _ => format!("I = {}", part.value),
            };
            text.push_str(&format!("  {} {name}({law});\n", KINDS[part.kind]));
            bonds.push_str(&if part.inward {
                format!("  bond j{k} -> {name};\n")
            } else {
                format!("  bond {name} -> j{k};\n")
            });
        }
    }
    format!("{text}{bonds}end Random;\n")
}

/// Every bond's effort and flow from the states by one linear system of all the model's
/// equations, then each state's rate. An element's port takes power in: with its bond
/// pointing out of it, its flow is −f and its effort e, so `q' = ±f` and `p' = e`.
fn independent_rates(g: &Graph, state: &dyn Fn(&str) -> f64) -> Option<Vec<(String, f64)>> {
    // Bonds: (from, to) as node names, and the TF between junctions.
    let mut bonds: Vec<(String, String)> = Vec::new();
    let mut tfs: Vec<(String, f64)> = Vec::new();
    for k in 1..g.zero.len() {
        let ((a, b), tf) = (edge(g, k), g.parent[k].2);
        match tf {
            Some(n) => {
                bonds.push((a, format!("t{k}")));
                bonds.push((format!("t{k}"), b));
                tfs.push((format!("t{k}"), n));
            }
            None => bonds.push((a, b)),
        }
    }
    for (k, parts) in g.parts.iter().enumerate() {
        for (i, part) in parts.iter().enumerate() {
            let name = format!("p{k}_{i}");
            bonds.push(if part.inward {
                (format!("j{k}"), name)
            } else {
                (name, format!("j{k}"))
            });
        }
    }
    let nb = bonds.len();
    let (e, f) = (|b: usize| b, |b: usize| nb + b);
    let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
    // Ports of a node: (bond, +1 if the bond points into the node).
    let ports = |node: &str| -> Vec<(usize, f64)> {
        bonds
            .iter()
            .enumerate()
            .filter_map(|(b, (from, to))| {
                if to == node {
                    Some((b, 1.0))
                } else if from == node {
                    Some((b, -1.0))
                } else {
                    None
                }
            })
            .collect()
    };
    for (k, zero) in g.zero.iter().enumerate() {
        let ps = ports(&format!("j{k}"));
        let (common, balance): (&dyn Fn(usize) -> usize, &dyn Fn(usize) -> usize) =
            if *zero { (&e, &f) } else { (&f, &e) };
        for w in ps.windows(2) {
            rows.push((vec![(common(w[0].0), 1.0), (common(w[1].0), -1.0)], 0.0));
        }
        rows.push((ps.iter().map(|&(b, s)| (balance(b), s)).collect(), 0.0));
    }
    for (name, n) in &tfs {
        let ps = ports(name);
        let (bin, bout) = (
            ps.iter().find(|p| p.1 > 0.0)?.0,
            ps.iter().find(|p| p.1 < 0.0)?.0,
        );
        // e_in = n e_out, f_out = n f_in
        rows.push((vec![(e(bin), 1.0), (e(bout), -n)], 0.0));
        rows.push((vec![(f(bout), 1.0), (f(bin), -n)], 0.0));
    }
    let mut rates = Vec::new();
    for (k, parts) in g.parts.iter().enumerate() {
        for (i, part) in parts.iter().enumerate() {
            let name = format!("p{k}_{i}");
            let (b, s) = ports(&name)[0];
            match part.kind {
                0 => rows.push((vec![(e(b), 1.0)], part.value)),
                1 => rows.push((vec![(f(b), 1.0)], part.value)),
                // Power into R: e f ≥ 0 with the bond into it.
                2 => rows.push((vec![(e(b), 1.0), (f(b), -s * part.value)], 0.0)),
                3 => {
                    let q = state(&format!("{name}.q"));
                    rows.push((vec![(e(b), 1.0)], q / part.value));
                    rates.push((format!("{name}.q"), f(b), s));
                }
                _ => {
                    let p = state(&format!("{name}.p"));
                    // With the bond out of it, the flow into it is −f; the effort is e.
                    rows.push((vec![(f(b), 1.0)], s * p / part.value));
                    rates.push((format!("{name}.p"), e(b), 1.0));
                }
            }
        }
    }
    let n = 2 * nb;
    if rows.len() != n {
        return None;
    }
    let mut a = DMatrix::zeros(n, n);
    let mut rhs = DVector::zeros(n);
    for (r, (terms, value)) in rows.iter().enumerate() {
        for &(c, v) in terms {
            a[(r, c)] += v;
        }
        rhs[r] = *value;
    }
    let x = a.lu().solve(&rhs)?;
    Some(
        rates
            .into_iter()
            .map(|(name, slot, s)| (name, s * x[slot]))
            .collect(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn random_linear_graphs_give_the_rates_of_all_their_equations(g in graph()) {
        let text = model(&g);
        let mut sources = Sources::new();
        // Causal conflicts (two sources on one junction, say) are the checker's business.
        let Ok(a) = pipeline::analyse(&mut sources, "random.bgl", &text) else {
            return Ok(());
        };
        // Storage in derivative causality is not independent: leave it to other tests.
        prop_assume!(a.equations.dependent.is_empty() && a.equations.algebraic.is_empty());
        let mut p = pipeline::prepare(&a, &SimulationOptions::default()).expect("prepares");
        // The states at 1, 2, 3, … in the model's order.
        let names: Vec<String> = a.equations.states.iter()
            .map(|s| a.equations.symbols.name(s.sym).to_string()).collect();
        let value = |name: &str| names.iter().position(|n| n == name).map_or(0.0, |i| 1.0 + i as f64);
        let y: Vec<f64> = p.order.iter().map(|&k| 1.0 + k as f64).collect();
        let mut rates = vec![0.0; y.len()];
        p.program.rhs(0.0, &y, &mut rates);
        let Some(expected) = independent_rates(&g, &value) else {
            return Ok(());
        };
        for (name, want) in expected {
            let k = names.iter().position(|n| *n == name).expect("a state");
            let solver_k = p.order.iter().position(|&m| m == k).expect("ordered");
            let got = rates[solver_k];
            prop_assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{name}: bgl {got}, equations {want}\n{text}"
            );
        }
    }
}

/// CSV numbers against C's own `%.12g`, through the C library: random doubles of every
/// exponent, and as many of the sizes a model's variables have (1e-7 to 1e15), where the
/// choice between fixed and exponent form and rounding's carries happen.
#[test]
fn csv_numbers_are_printfs_twelve_digits() {
    extern "C" {
        fn snprintf(buf: *mut std::ffi::c_char, n: usize, fmt: *const std::ffi::c_char, ...)
            -> i32;
    }
    let mut x = 0x9e37_79b9_7f4a_7c15_u64;
    for _ in 0..20_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let size = 10f64.powi((x % 23) as i32 - 7) * (x >> 11) as f64 / (1u64 << 53) as f64;
        // Thirteen digits ending in 5, and their neighbours: where rounding shortest
        // digits to twelve could differ from rounding the exact value.
        let tie = ((x >> 20) % 9_000_000_000_000 + 1_000_000_000_000) as f64 * 10.0 + 5.0;
        let tie = tie * 10f64.powi((x % 31) as i32 - 20);
        let near = [
            tie,
            f64::from_bits(tie.to_bits() + 1),
            f64::from_bits(tie.to_bits() - 1),
        ];
        // Carries: 9.99999999999 and more nines.
        let nines = (1.0 - 10f64.powi(-((x % 5) as i32 + 12))) * 10f64.powi((x % 40) as i32 - 20);
        for v in [
            f64::from_bits(x),
            size,
            -size,
            (size * 1e6).round() / 1e6,
            nines,
        ]
        .into_iter()
        .chain(near)
        {
            if !v.is_finite() || v == 0.0 {
                continue;
            }
            let mut buf = [0 as std::ffi::c_char; 64];
            // SAFETY: a 64-byte buffer, its size given; `%.12g` of one double.
            unsafe { snprintf(buf.as_mut_ptr(), 64, c"%.12g".as_ptr(), v) };
            // SAFETY: snprintf wrote a NUL-terminated string into `buf`.
            let c = unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }.to_string_lossy();
            // C writes the exponent with a sign and two digits at least.
            let c = c.replace("e+", "e").replace("e-0", "e-").replace("e0", "e");
            assert_eq!(bgl::report::format_value(v), c, "{v:e}");
        }
    }
}

/// An expression's structure with no spans, written independently of the printer under
/// test: what "the same tree" means below.
fn shape(e: &bgl::syntax::ast::Expr) -> String {
    use bgl::syntax::ast::ExprKind::*;
    match &e.kind {
        Number(v) => format!("N{}", v.to_bits()),
        Name(p) => format!("V{}", bgl::syntax::ast::dotted(p)),
        Neg(x) => format!("Neg[{}]", shape(x)),
        Not(x) => format!("Not[{}]", shape(x)),
        Binary(op, a, b) => format!("{op:?}[{},{}]", shape(a), shape(b)),
        Call(f, args) => format!(
            "C{}[{}]",
            f.name,
            args.iter().map(shape).collect::<Vec<_>>().join(",")
        ),
        If(c, a, b) => format!("If[{},{},{}]", shape(c), shape(a), shape(b)),
        BondVar(n, v) => format!("B{n}.{}", v.name),
    }
}

/// Expression text as a person writes it: few parentheses, any precedence.
fn expression_text() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        (0u32..1000).prop_map(|n| n.to_string()),
        (1e-300f64..1e300).prop_map(|v| format!("{v:e}")),
        Just("x".to_string()),
        Just("m.p".to_string()),
        Just("time".to_string()),
        Just("bond[3].e".to_string()),
    ];
    leaf.prop_recursive(5, 40, 3, |inner| {
        prop_oneof![
            (
                inner.clone(),
                prop::sample::select(vec![
                    "+", "-", "*", "/", "^", "<", ">=", "==", "<>", "and", "or"
                ]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("{a} {op} {b}")),
            inner.clone().prop_map(|a| format!("-{a}")),
            inner.clone().prop_map(|a| format!("({a})")),
            inner.clone().prop_map(|a| format!("not ({a})")),
            inner.clone().prop_map(|a| format!("sin({a})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("atan2({a}, {b})")),
            (inner.clone(), inner.clone(), inner)
                .prop_map(|(c, a, b)| format!("(if {c} then {a} else {b})")),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    /// Printing a parsed expression and parsing it again gives the same tree.
    #[test]
    fn printed_expressions_parse_to_the_same_tree(text in expression_text()) {
        let mut sources = Sources::new();
        let file = sources.add("e", &text);
        let parsed = bgl::syntax::parse_expr(&sources, file);
        // Text the grammar refuses (`a < b < c`) is the parser tests' business; too many
        // refusals fail the test, so that it cannot pass on nothing.
        prop_assume!(parsed.is_ok());
        let first = parsed.expect("parsed");
        let printed = bgl::syntax::print::expr_text(&first);
        let again = sources.add("printed", &printed);
        let second = bgl::syntax::parse_expr(&sources, again)
            .map_err(|d| TestCaseError::fail(format!("`{printed}` does not parse: {d:?}")))?;
        prop_assert_eq!(shape(&first), shape(&second), "`{}` printed as `{}`", text, printed);
    }

    /// Printing a random bond graph's model and parsing it again gives the same model:
    /// the same state equations, symbol for symbol.
    #[test]
    fn printed_models_analyse_to_the_same_equations(g in graph()) {
        let text = model(&g);
        let mut sources = Sources::new();
        let Ok(a) = pipeline::analyse(&mut sources, "random.bgl", &text) else {
            return Ok(());
        };
        let file = sources.add("parsed.bgl", &text);
        let tree = bgl::syntax::parse_file(&sources, file).expect("parses");
        let printed = bgl::syntax::print::model_text(&tree.models[0], "model");
        let b = pipeline::analyse(&mut sources, "printed.bgl", &printed).expect("the printed model analyses");
        let style = bgl::equations::Style::Element;
        prop_assert_eq!(
            bgl::report::equations_text(&a, style),
            bgl::report::equations_text(&b, style),
            "printed as\n{}", printed
        );
    }
}

/// Every example model (those without components of their own) printed and parsed again
/// gives the same state equations.
#[test]
fn every_example_printed_analyses_to_the_same_equations() {
    let mut checked = 0;
    for path in crate::common::example_files() {
        let text = crate::common::read(&path);
        let mut sources = Sources::new();
        let file = sources.add("example.bgl", &text);
        let tree = bgl::syntax::parse_file(&sources, file).expect("parses");
        if !tree.components.is_empty() {
            continue;
        }
        let a = crate::common::analyse_text("example.bgl", &text);
        let printed = bgl::syntax::print::model_text(&tree.models[0], "model");
        let b = crate::common::analyse_text("printed.bgl", &printed);
        let style = bgl::equations::Style::Element;
        assert_eq!(
            bgl::report::equations_text(&a, style),
            bgl::report::equations_text(&b, style),
            "{path}"
        );
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} examples without components");
}
