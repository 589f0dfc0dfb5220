use crate::analysis::{BodePoint, Linear, Mode, Numeric, TransferFunction};
use crate::equations::{naming_of, Style};
use crate::pipeline::Analysis;
use crate::symbolic::{format_number, Expr, Printer, Sym};
use nalgebra::{Complex, DMatrix};
use serde_json::{json, Value};

const NAMES: [&str; 4] = ["A", "B", "C", "D"];

fn numeric_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Each matrix as rows of printed entries: symbolic expressions or numbers.
fn printed(
    a: &Analysis,
    lin: &Linear,
    num: Option<&Numeric>,
    style: Style,
) -> [Vec<Vec<String>>; 4] {
    let name = |s: Sym| naming_of(&a.model, &a.equations.symbols, style, s);
    let printer = Printer::new(&name).tidied();
    let sym = |m: &Vec<Vec<Expr>>| {
        m.iter()
            .map(|r| r.iter().map(|e| printer.print(e)).collect())
            .collect()
    };
    let numb = |m: &DMatrix<f64>| {
        numeric_rows(m)
            .iter()
            .map(|r| r.iter().map(|v| format_number(*v)).collect())
            .collect()
    };
    match num {
        None => [sym(&lin.a), sym(&lin.b), sym(&lin.c), sym(&lin.d)],
        Some(n) => [numb(&n.a), numb(&n.b), numb(&n.c), numb(&n.d)],
    }
}

fn labels(lin: &Linear) -> [(&[String], &[String]); 4] {
    [
        (&lin.states, &lin.states),
        (&lin.states, &lin.inputs),
        (&lin.outputs, &lin.states),
        (&lin.outputs, &lin.inputs),
    ]
}

/// The four matrices with named rows and columns.
pub fn linear_text(a: &Analysis, lin: &Linear, num: Option<&Numeric>, style: Style) -> String {
    let mut out = String::new();
    for ((matrix, rows), (row_names, col_names)) in NAMES
        .iter()
        .zip(printed(a, lin, num, style))
        .zip(labels(lin))
    {
        out.push_str(&format!(
            "{matrix} ({} × {})\n",
            row_names.len(),
            col_names.len()
        ));
        if col_names.is_empty() || row_names.is_empty() {
            out.push_str("  (empty)\n\n");
            continue;
        }
        let first = row_names.iter().map(String::len).max().unwrap_or(0);
        let width: Vec<usize> = (0..col_names.len())
            .map(|j| {
                rows.iter()
                    .map(|r| r[j].len())
                    .chain([col_names[j].len()])
                    .max()
                    .unwrap_or(1)
            })
            .collect();
        out.push_str(&format!("  {:first$}", ""));
        for (j, c) in col_names.iter().enumerate() {
            out.push_str(&format!("  {:>w$}", c, w = width[j]));
        }
        out.push('\n');
        for (r, row) in row_names.iter().zip(&rows) {
            out.push_str(&format!("  {r:first$}"));
            for (j, v) in row.iter().enumerate() {
                out.push_str(&format!("  {:>w$}", v, w = width[j]));
            }
            out.push('\n');
        }
        out.push('\n');
    }
    out
}

/// `{"states", "inputs", "outputs", "A", "B", "C", "D"}`: numbers, or infix strings.
pub fn linear_json(a: &Analysis, lin: &Linear, num: Option<&Numeric>, style: Style) -> Value {
    let mut v = json!({"states": lin.states, "inputs": lin.inputs, "outputs": lin.outputs});
    match num {
        Some(n) => {
            for (k, m) in NAMES.iter().zip([&n.a, &n.b, &n.c, &n.d]) {
                v[*k] = json!(numeric_rows(m));
            }
        }
        None => {
            for (k, rows) in NAMES.iter().zip(printed(a, lin, None, style)) {
                v[*k] = json!(rows);
            }
        }
    }
    v
}

/// An Octave/MATLAB script defining A, B, C, D and the names.
pub fn linear_matlab(a: &Analysis, lin: &Linear, num: Option<&Numeric>, style: Style) -> String {
    let cell = |names: &[String]| {
        format!(
            "{{{}}}",
            names
                .iter()
                .map(|n| format!("'{n}'"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let mut out = format!(
        "% {}: x' = A*x + B*u, y = C*x + D*u (written by bgl)\n",
        a.model.name
    );
    out.push_str(&format!(
        "states = {};\ninputs = {};\noutputs = {};\n",
        cell(&lin.states),
        cell(&lin.inputs),
        cell(&lin.outputs)
    ));
    for (k, rows) in NAMES.iter().zip(printed(a, lin, num, style)) {
        let body: Vec<String> = rows.iter().map(|r| r.join(", ")).collect();
        out.push_str(&format!("{k} = [{}];\n", body.join("; ")));
    }
    out
}

fn complex(z: &Complex<f64>) -> String {
    let f = super::format_value;
    if z.im == 0.0 {
        f(z.re)
    } else {
        format!(
            "{} {} {}i",
            f(z.re),
            if z.im < 0.0 { "-" } else { "+" },
            f(z.im.abs())
        )
    }
}

fn polynomial(coefficients: &[String]) -> String {
    let terms: Vec<String> = coefficients
        .iter()
        .enumerate()
        .rev()
        .filter(|(_, c)| c.as_str() != "0")
        .map(|(k, c)| match k {
            0 => format!("({c})"),
            1 => format!("({c})*s"),
            _ => format!("({c})*s^{k}"),
        })
        .collect();
    if terms.is_empty() {
        "0".to_string()
    } else {
        terms.join(" + ")
    }
}

pub fn transfer_text(a: &Analysis, tf: &TransferFunction, style: Style) -> String {
    let name = |s: Sym| naming_of(&a.model, &a.equations.symbols, style, s);
    let printer = Printer::new(&name).tidied();
    let num: Vec<String> = tf.numerator.iter().map(|v| format_number(*v)).collect();
    let den: Vec<String> = tf.denominator.iter().map(|v| format_number(*v)).collect();
    let mut out = format!("H(s) = [{}] / [{}]\n", polynomial(&num), polynomial(&den));
    if let Some((n, d)) = &tf.symbolic {
        let p = |e: &[Expr]| polynomial(&e.iter().map(|x| printer.print(x)).collect::<Vec<_>>());
        out.push_str(&format!("H(s) = [{}] / [{}]\n", p(n), p(d)));
    }
    // An empty list says so, rather than ending the line.
    let list = |roots: &[_]| match roots.iter().map(complex).collect::<Vec<_>>() {
        r if r.is_empty() => "none".to_string(),
        r => r.join(", "),
    };
    out.push_str(&format!("poles: {}\n", list(&tf.poles)));
    out.push_str(&format!("zeros: {}\n", list(&tf.zeros)));
    out.push_str(&format!("static gain: {}\n", format_number(tf.gain)));
    out
}

pub fn transfer_json(a: &Analysis, tf: &TransferFunction, style: Style) -> Value {
    let name = |s: Sym| naming_of(&a.model, &a.equations.symbols, style, s);
    let printer = Printer::new(&name).tidied();
    let pairs = |zs: &[Complex<f64>]| zs.iter().map(|z| json!([z.re, z.im])).collect::<Vec<_>>();
    let mut v = json!({
        "numerator": tf.numerator, "denominator": tf.denominator,
        "poles": pairs(&tf.poles), "zeros": pairs(&tf.zeros), "gain": tf.gain,
    });
    if let Some((n, d)) = &tf.symbolic {
        v["symbolic"] = json!({
            "numerator": n.iter().map(|e| printer.print(e)).collect::<Vec<_>>(),
            "denominator": d.iter().map(|e| printer.print(e)).collect::<Vec<_>>(),
        });
    }
    v
}

pub fn modes_text(lin: &Linear, modes: &[Mode]) -> String {
    if modes.is_empty() {
        return "no states, so no modes: the model is static\n".to_string();
    }
    let mut out = String::from(
        "eigenvalue                      natural frequency [rad/s]  damping  states taking part\n",
    );
    for m in modes {
        // The states with at least a tenth of the largest share.
        let most = m.participation.iter().fold(0.0_f64, |a, &p| a.max(p));
        let taking: Vec<String> = lin
            .states
            .iter()
            .zip(&m.participation)
            .filter(|(_, p)| **p >= 0.1 * most)
            .map(|(s, p)| format!("{s} ({p:.2})"))
            .collect();
        // A damping of -0.0000 is zero.
        let damping = if m.damping.abs() < 5e-5 {
            0.0
        } else {
            m.damping
        };
        out.push_str(&format!(
            "{:30}  {:>25}  {:>7.4}  {}\n",
            complex(&m.eigenvalue),
            super::format_value(m.natural_frequency),
            damping,
            taking.join(", ")
        ));
    }
    out
}

pub fn bode_csv(points: &[BodePoint]) -> String {
    let mut out = String::from("omega,magnitude_db,phase_deg\n");
    for p in points {
        out.push_str(&format!(
            "{},{},{}\n",
            super::format_value(p.omega),
            super::format_value(p.magnitude_db),
            super::format_value(p.phase_deg)
        ));
    }
    out
}
