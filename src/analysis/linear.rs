//! `x' = A x + B u`, `y = C x + D u`: the Jacobians of the state equations, symbolic in
//! the model's names and numeric at an operating point.

use crate::diagnostics::{code, Diagnostic, Result};
use crate::equations::{naming_of, Style};
use crate::model::SymKind;
use crate::pipeline::{self, Analysis, SimulationOptions};
use crate::symbolic::{diff, simplify, Expr, Sym};
use nalgebra::{DMatrix, DVector};

/// The state-space form, with named rows and columns.
#[derive(Clone, Debug)]
pub struct Linear {
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    pub state_syms: Vec<Sym>,
    pub input_syms: Vec<Sym>,
    pub a: Vec<Vec<Expr>>,
    pub b: Vec<Vec<Expr>>,
    pub c: Vec<Vec<Expr>>,
    pub d: Vec<Vec<Expr>>,
    /// Whether A, B, C, D depend on the states, time or modes (a nonlinear model).
    pub nonlinear: bool,
    /// A DAE's algebraic unknowns `z` and the derivatives that eliminate them: then A, B,
    /// C, D above are the derivatives with `z` held, and [`Linear::numeric`] removes `z`
    /// at the point, through `0 = g(x, z, u)`.
    pub algebraic: Option<Box<Eliminated>>,
}

/// The derivatives by a DAE's algebraic unknowns, and of their equations `0 = g(x, z, u)`:
/// at a point, `dz = −g_z⁻¹ (g_x dx + g_u du)`, so that `A = f_x − f_z g_z⁻¹ g_x`, and the
/// same for B, C and D (the implicit function theorem).
#[derive(Clone, Debug)]
pub struct Eliminated {
    pub syms: Vec<Sym>,
    /// `∂f/∂z`, `∂h/∂z` (the outputs'), and the equations' `∂g/∂x`, `∂g/∂z`, `∂g/∂u`.
    f_z: Vec<Vec<Expr>>,
    h_z: Vec<Vec<Expr>>,
    g_x: Vec<Vec<Expr>>,
    g_z: Vec<Vec<Expr>>,
    g_u: Vec<Vec<Expr>>,
}

/// A, B, C, D at a point.
#[derive(Clone, Debug)]
pub struct Numeric {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
}

/// Where a model is linearised.
#[derive(Clone, Debug, PartialEq)]
pub enum OperatingPoint {
    /// The start values.
    Start,
    /// The simulated state at a time.
    Time(f64),
    /// A steady state found by Newton's method from the start values.
    Steady,
}

/// Each row's derivatives by each of `by`: differentiated only by the symbols the row
/// holds (the rest are zero), so that a sparse model costs its size, not rows × columns
/// differentiations.
fn jacobian(rows: &[Expr], by: &[Sym]) -> Vec<Vec<Expr>> {
    rows.iter()
        .map(|r| {
            let held = r.symbols();
            by.iter()
                .map(|s| {
                    if held.contains(s) {
                        diff(r, *s)
                    } else {
                        Expr::zero()
                    }
                })
                .collect()
        })
        .collect()
}

/// The most states linear analysis takes: its matrices are dense, n² entries each.
pub const MAX_LINEAR_STATES: usize = 2000;

/// The symbolic state-space form. The inputs are the sources and declared inputs whose
/// value depends neither on the states nor on another input (a source of `e = F` is a
/// function of the input `F`, which is then the input); the outputs are the model's
/// outputs, or the states when there are none. In `Style::Element` the moduli are
/// replaced by their laws; in `Style::Campg` they stay.
pub fn linearize(a: &Analysis, style: Style) -> Result<Linear> {
    let eqs = &a.equations;
    if eqs.states.len() > MAX_LINEAR_STATES {
        return Err(vec![Diagnostic::error(
            code::USAGE,
            format!(
                "the model has {} states, more than the {MAX_LINEAR_STATES} that linear analysis takes",
                eqs.states.len()
            ),
        )
        .primary(a.model.name_span, "this model")
        .help(format!(
            "A alone would be {:.1} GB of numbers (it is dense: n² of them); analyse a smaller model, or simulate this one",
            (eqs.states.len() as f64).powi(2) * 8e-9
        ))]);
    }
    let state_syms: Vec<Sym> = eqs.states.iter().map(|s| s.sym).collect();
    let is_signal = |s: Sym| matches!(eqs.symbols.kind(s), SymKind::Source(_) | SymKind::Input(_));
    let depends_on_state = |e: &Expr| {
        e.symbols().iter().any(|s| {
            state_syms.contains(s)
                || matches!(
                    eqs.symbols.kind(*s),
                    SymKind::Output(_) | SymKind::AuxState(_)
                )
        })
    };
    let mut input_syms: Vec<Sym> = eqs
        .laws
        .keys()
        .copied()
        .filter(|&s| is_signal(s))
        .filter(|s| !depends_on_state(&eqs.laws[s]))
        .filter(|&s| {
            let law = eqs.kept.law(s).unwrap_or(Expr::Sym(s));
            !law.symbols().into_iter().any(|u| u != s && is_signal(u))
        })
        .collect();
    input_syms.sort();
    // The moduli (and state-dependent sources) become their laws in element style.
    let keep = |s: Sym| match eqs.symbols.kind(s) {
        SymKind::Source(_) | SymKind::Input(_) if input_syms.contains(&s) => false,
        SymKind::Modulus(_) => style == Style::Element,
        SymKind::Source(_) | SymKind::Input(_) => true,
        _ => false,
    };
    let substitute = |e: &Expr| {
        let mut e = e.clone();
        // Laws may refer to other laws: substitute until none is left (a chain of them
        // is at most as long as there are laws).
        for _ in 0..=eqs.laws.len() {
            // In the others (a source of `e = F` becomes the input `F`, not its value).
            let next = simplify(&e.substitute(&|s| if keep(s) { eqs.kept.law(s) } else { None }));
            if next == e {
                break;
            }
            e = next;
        }
        e
    };
    let rhs: Vec<Expr> = eqs.rhs().iter().map(substitute).collect();
    let name = |s: Sym| naming_of(&a.model, &eqs.symbols, style, s);
    let (outputs, output_exprs): (Vec<String>, Vec<Expr>) = if a.model.outputs.is_empty() {
        state_syms.iter().map(|s| (name(*s), Expr::Sym(*s))).unzip()
    } else {
        a.model
            .outputs
            .iter()
            .zip(eqs.outputs_kept())
            .map(|(o, e)| (o.name.clone(), substitute(&e)))
            .unzip()
    };
    let matrices = [
        jacobian(&rhs, &state_syms),
        jacobian(&rhs, &input_syms),
        jacobian(&output_exprs, &state_syms),
        jacobian(&output_exprs, &input_syms),
    ];
    let time = a.model.time;
    let nonlinear = matrices.iter().flatten().flatten().any(|e| {
        e.symbols()
            .iter()
            .any(|s| state_syms.contains(s) || *s == time)
            || has_relation(e)
    });
    let [am, bm, cm, dm] = matrices;
    let algebraic = (!eqs.algebraic.is_empty()).then(|| {
        let syms: Vec<Sym> = eqs.algebraic.iter().map(|z| z.sym).collect();
        let g: Vec<Expr> = eqs
            .algebraic
            .iter()
            .map(|z| substitute(&z.residual_kept))
            .collect();
        Box::new(Eliminated {
            f_z: jacobian(&rhs, &syms),
            h_z: jacobian(&output_exprs, &syms),
            g_x: jacobian(&g, &state_syms),
            g_z: jacobian(&g, &syms),
            g_u: jacobian(&g, &input_syms),
            syms,
        })
    });
    Ok(Linear {
        states: state_syms.iter().map(|s| name(*s)).collect(),
        inputs: input_syms.iter().map(|s| name(*s)).collect(),
        outputs,
        state_syms,
        input_syms,
        a: am,
        b: bm,
        c: cm,
        d: dm,
        // A DAE's matrices are found at a point, where its loop is solved.
        nonlinear: nonlinear || algebraic.is_some(),
        algebraic,
    })
}

/// The symbolic form is an explicit ODE's: a DAE's algebraic unknowns are eliminated
/// only at a point.
pub fn symbolic_form(a: &Analysis, lin: &Linear) -> Result<()> {
    match &lin.algebraic {
        None => Ok(()),
        Some(_) => Err(vec![Diagnostic::error(
            code::USAGE,
            "this model is a DAE: its linear form is found at an operating point, not symbolically",
        )
        .primary(a.model.name_span, "it has nonlinear algebraic loops")
        .help("leave out --symbolic: the matrices at the point (`--at start`, `--at steady`, `--at t=…`) eliminate the loop's unknowns there")]),
    }
}

fn has_relation(e: &Expr) -> bool {
    let mut found = false;
    e.for_each_node(&mut |x| {
        found |= matches!(
            x,
            Expr::Cmp(..)
                | Expr::Call(
                    crate::symbolic::Func::Sign | crate::symbolic::Func::Floor,
                    _
                )
        )
    });
    found
}

impl Linear {
    /// The matrices at a point: `values` gives every symbol (parameters, states, time,
    /// inputs, moduli) its value.
    pub fn numeric(&self, values: &[f64]) -> Numeric {
        let m = |rows: &Vec<Vec<Expr>>, cols: usize| {
            DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j].eval(values))
        };
        let (n, k) = (self.states.len(), self.inputs.len());
        let mut num = Numeric {
            a: m(&self.a, n),
            b: m(&self.b, k),
            c: m(&self.c, n),
            d: m(&self.d, k),
        };
        if let Some(z) = &self.algebraic {
            let w = z.syms.len();
            // dz = S dx + T du, from g_z dz = −g_x dx − g_u du; NaN where g_z is singular.
            let g_z = m(&z.g_z, w);
            let solve = |rhs: DMatrix<f64>| {
                let cols = rhs.ncols();
                g_z.clone()
                    .lu()
                    .solve(&-rhs)
                    .unwrap_or_else(|| DMatrix::from_element(w, cols, f64::NAN))
            };
            let (s, t) = (solve(m(&z.g_x, n)), solve(m(&z.g_u, k)));
            let (f_z, h_z) = (m(&z.f_z, w), m(&z.h_z, w));
            num.a += &f_z * &s;
            num.b += &f_z * &t;
            num.c += &h_z * &s;
            num.d += &h_z * &t;
        }
        num
    }

    pub fn input(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|n| n == name)
    }

    pub fn output(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|n| n == name)
    }
}

/// The value of every symbol at an operating point: parameters, states, time, and the
/// laws of sources and moduli.
pub fn operating_point(
    a: &Analysis,
    overrides: &[(usize, f64)],
    at: &OperatingPoint,
) -> Result<Vec<f64>> {
    let eqs = &a.equations;
    let mut values = a.model.constant_values(overrides).map_err(|d| vec![d])?;
    values.resize(eqs.symbols.len(), f64::NAN);
    let start = a
        .model
        .experiment
        .start
        .as_ref()
        .map_or(0.0, |s| s.value.eval(&values));
    let starts: Vec<f64> = eqs.starts.iter().map(|s| s.eval(&values)).collect();
    let (time, states) = match at {
        OperatingPoint::Start => (start, starts),
        OperatingPoint::Time(t) if *t == start => (start, starts),
        OperatingPoint::Time(t) => {
            // Only the state at `t` is wanted: one output interval.
            let options = SimulationOptions {
                stop: Some(*t),
                interval: Some(*t - start),
                overrides: overrides.to_vec(),
                ..SimulationOptions::default()
            };
            let run = pipeline::simulate(a, &options)?;
            let last = run.rows.last().cloned().unwrap_or_default();
            (*t, last[..eqs.states.len()].to_vec())
        }
        OperatingPoint::Steady => (start, steady_state(a, &mut values, start, starts)?),
    };
    if !matches!(at, OperatingPoint::Steady) {
        settle(a, &mut values, time, &states)?;
    }
    fill(a, &mut values, time, &states);
    differentiable(a, &values)?;
    Ok(values)
}

/// Writes a DAE's algebraic unknowns at time `time` and the states `states` into `values`
/// (which holds the constants): Newton's method on its loops' equations from zero, on the
/// compiled program as a run starts.
fn settle(a: &Analysis, values: &mut [f64], time: f64, states: &[f64]) -> Result<()> {
    let eqs = &a.equations;
    if eqs.algebraic.is_empty() {
        return Ok(());
    }
    let compiled = pipeline::compile(a)?;
    let mut program = compiled.program.clone();
    program.set_parameters(values);
    let x: Vec<f64> = compiled.order.iter().map(|&k| states[k]).collect();
    let Some(y) = crate::solve::settled(&mut program, time, &x) else {
        return Err(vec![Diagnostic::error(
            code::NO_STEADY_STATE,
            "the model's algebraic loops do not settle at the operating point",
        )
        .primary(a.model.name_span, "linearised here")
        .help("Newton's method found no values of the loops' unknowns there: linearise at another point with `--at`")]);
    };
    for (z, v) in eqs.algebraic.iter().zip(&y[x.len()..]) {
        values[z.sym.0 as usize] = *v;
    }
    Ok(())
}

/// A relation exactly on its edge at the point (a slack cable at zero stretch) makes the
/// model not differentiable there.
fn differentiable(a: &Analysis, values: &[f64]) -> Result<()> {
    let mut edge = None;
    let residuals = a.equations.algebraic.iter().map(|z| &z.residual);
    for r in a.equations.rhs_full.iter().chain(residuals) {
        r.for_each_node(&mut |x| {
            if let Expr::Cmp(_, l, r) = x {
                if edge.is_none() && l.eval(values) == r.eval(values) {
                    edge = Some(x.clone());
                }
            }
        });
    }
    match edge {
        None => Ok(()),
        Some(relation) => {
            let name = |s: Sym| naming_of(&a.model, &a.equations.symbols, Style::Element, s);
            let text = crate::symbolic::Printer::new(&name).print(&relation);
            Err(vec![Diagnostic::error(code::NOT_DIFFERENTIABLE, format!("the model is not differentiable at the operating point: `{text}` is on its edge"))
                .primary(a.model.name_span, "linearised here")
                .help("a piecewise law switches exactly here; linearise at another point with `--at t=…` or other start values")])
        }
    }
}

/// Writes time, the states and every law's value into `values`.
fn fill(a: &Analysis, values: &mut [f64], time: f64, states: &[f64]) {
    let eqs = &a.equations;
    values[a.model.time.0 as usize] = time;
    for (s, v) in eqs.states.iter().zip(states) {
        values[s.sym.0 as usize] = *v;
    }
    let mut laws: Vec<(&Sym, &Expr)> = eqs.laws.iter().collect();
    laws.sort_by_key(|(s, _)| **s);
    for (s, e) in laws {
        values[s.0 as usize] = e.eval(values);
    }
}

/// Newton's method on `f(x) = 0` with the analytic Jacobian; a DAE's on `f(x, z) = 0`,
/// `g(x, z) = 0` together, its unknowns `z` settled at the start values first. Leaves
/// the unknowns' values in `values` (which holds the constants).
fn steady_state(a: &Analysis, values: &mut [f64], time: f64, start: Vec<f64>) -> Result<Vec<f64>> {
    let eqs = &a.equations;
    let n = start.len();
    let syms: Vec<Sym> = eqs.states.iter().map(|s| s.sym).collect();
    let algebraic: Vec<Sym> = eqs.algebraic.iter().map(|z| z.sym).collect();
    let unknowns: Vec<Sym> = syms.iter().chain(&algebraic).copied().collect();
    let residuals = eqs.algebraic.iter().map(|z| z.residual.clone());
    let rows: Vec<Expr> = eqs.rhs_full.iter().cloned().chain(residuals).collect();
    let jac = jacobian(&rows, &unknowns);
    settle(a, values, time, &start)?;
    let mut x = start;
    x.extend(algebraic.iter().map(|z| values[z.0 as usize]));
    for _ in 0..100 {
        fill(a, values, time, &x[..n]);
        for (z, v) in algebraic.iter().zip(&x[n..]) {
            values[z.0 as usize] = *v;
        }
        let f = DVector::from_iterator(x.len(), rows.iter().map(|r| r.eval(values)));
        let scale = 1.0 + x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if f.amax() <= 1e-10 * scale {
            x.truncate(n);
            return Ok(x);
        }
        let j = DMatrix::from_fn(x.len(), x.len(), |i, k| jac[i][k].eval(values));
        let Some(step) = j.lu().solve(&-f) else { break };
        for (xi, d) in x.iter_mut().zip(step.iter()) {
            *xi += d;
        }
        if x.iter().any(|v| !v.is_finite()) {
            break;
        }
    }
    Err(vec![Diagnostic::error(code::NO_STEADY_STATE, "no steady state found")
        .primary(a.model.name_span, "Newton's method from the start values did not converge")
        .help("the model may have no equilibrium (a constant force on a free mass), or none near the start values: give start values near one, or linearise at a time with `--at t=…`")])
}

/// Which part of the linear model a command reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Needs {
    /// A, B, C and D whole.
    All,
    /// A and B: the dynamics and the inputs.
    States,
    /// A alone (the modes).
    Dynamics,
    /// A, and the column of B, the row of C and the entry of D of one input and output.
    Channel(usize, usize),
}

/// The matrices at the operating point, checked where the command reads them: a
/// non-finite entry means the model has a kink or singularity there.
pub fn finite(a: &Analysis, lin: &Linear, num: &Numeric, needs: Needs) -> Result<()> {
    let cells =
        |rows: usize, cols: usize| (0..rows).flat_map(move |i| (0..cols).map(move |j| (i, j)));
    let (n, m, p) = (num.a.nrows(), num.b.ncols(), num.c.nrows());
    // Each matrix by name, with the cells read.
    type Part<'m> = (&'static str, &'m DMatrix<f64>, Vec<(usize, usize)>);
    let wanted: Vec<Part> = match needs {
        Needs::All => vec![
            ("A", &num.a, cells(n, n).collect()),
            ("B", &num.b, cells(n, m).collect()),
            ("C", &num.c, cells(p, n).collect()),
            ("D", &num.d, cells(p, m).collect()),
        ],
        Needs::Dynamics => vec![("A", &num.a, cells(n, n).collect())],
        Needs::States => vec![
            ("A", &num.a, cells(n, n).collect()),
            ("B", &num.b, cells(n, m).collect()),
        ],
        Needs::Channel(u, y) => vec![
            ("A", &num.a, cells(n, n).collect()),
            ("B", &num.b, (0..n).map(|i| (i, u)).collect()),
            ("C", &num.c, (0..n).map(|j| (y, j)).collect()),
            ("D", &num.d, vec![(y, u)]),
        ],
    };
    for (name, m, at) in wanted {
        if let Some(&(i, j)) = at.iter().find(|&&(i, j)| !m[(i, j)].is_finite()) {
            let (row, col) = match name {
                "A" => (&lin.states[i], &lin.states[j]),
                "B" => (&lin.states[i], &lin.inputs[j]),
                "C" => (&lin.outputs[i], &lin.states[j]),
                _ => (&lin.outputs[i], &lin.inputs[j]),
            };
            return Err(vec![Diagnostic::error(
                code::NOT_DIFFERENTIABLE,
                format!(
                    "the model is not differentiable at the operating point: {name}[{}, {}], the derivative of `{row}` by `{col}`, is {}",
                    i + 1,
                    j + 1,
                    m[(i, j)]
                ),
            )
            .primary(a.model.name_span, "linearised here")
            .help("a law has a kink or a singularity at this point: choose another with `--at`")]);
        }
    }
    Ok(())
}

/// The outputs whose rows of C or D are not finite at the point: outputs that are not
/// differentiable there (a distance at zero), which the dynamics do not depend on.
pub fn rough_outputs(lin: &Linear, num: &Numeric) -> Vec<String> {
    (0..num.c.nrows())
        .filter(|&i| {
            num.c
                .row(i)
                .iter()
                .chain(num.d.row(i).iter())
                .any(|v| !v.is_finite())
        })
        .map(|i| lin.outputs[i].clone())
        .collect()
}
