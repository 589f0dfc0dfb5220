//! `bgl export --to matlab`: MATLAB/Octave function files and a driver script, as the
//! seed's CAMP-G did for MATLAB and Simulink.
//!
//! - `NAME_rhs.m`: `dx = NAME_rhs(t, x, p, m)`, the state equations (in CAMP-G's names
//!   with `--style campg`: states `P5`, `Q2`, moduli `I5`, `C2`);
//! - `NAME_parameters.m`, `NAME_start.m`, `NAME_outputs.m`;
//! - `NAME_events.m` and `NAME_modes.m`: each relation (`q > 0`) is held in `m` between
//!   events, as bgl's solver holds it, and its gap is an event function;
//! - `NAME_linear.m` for a linear model (of up to [`LINEAR_STATES`] states): A, B, C, D;
//! - `run_NAME.m`: the driver, a script that integrates with `ode15s` from event to event
//!   and leaves `t`, `x` (the states in bgl's order) and `y` (the outputs) behind.
//!
//! A DAE's algebraic unknowns follow the states in `x` and its residuals the rates in
//! `dx`, for `ode15s` with the mass matrix `diag(1…1, 0…0)`; `NAME_settle.m` solves the
//! loops where a run starts afresh and `NAME_slope.m` gives every variable's rate there.

use super::{unique_identifiers, Facts};
use crate::analysis::linearize;
use crate::compile::{gap_rate, sine_rates, time_tables, Freezer, Frozen, STEPS_PER_INPUT_PERIOD};
use crate::equations::{naming_of, Style};
use crate::model::SymKind;
use crate::symbolic::{format_number, CmpOp, Expr, Printer, Sym};
use rustc_hash::FxHashMap as HashMap;
use std::fmt::Write;

/// Names the export's own code uses, which no model name may take.
const RESERVED: &[&str] = &[
    "t",
    "x",
    "p",
    "m",
    "dx",
    "y",
    "value",
    "isterminal",
    "direction",
    "x0",
    "A",
    "B",
    "C",
    "D",
    "break",
    "case",
    "catch",
    "classdef",
    "continue",
    "else",
    "elseif",
    "end",
    "for",
    "function",
    "global",
    "if",
    "otherwise",
    "parfor",
    "persistent",
    "return",
    "spmd",
    "switch",
    "try",
    "while",
    "pi",
    "inf",
    "nan",
    "eps",
    "i",
    "j",
    "e",
];

/// The most states a linear model's `NAME_linear.m` (dense A, B, C, D) is written for.
pub const LINEAR_STATES: usize = 200;

fn list(values: impl Iterator<Item = String>) -> String {
    values.collect::<Vec<_>>().join(" ")
}

fn comment(text: &str) -> String {
    text.replace('\n', " ")
}

pub fn files(facts: &Facts, style: Style) -> Vec<(String, String)> {
    let a = facts.analysis;
    let model = &a.model;
    let eqs = &a.equations;
    let base = super::identifier(&facts.name);
    let state_syms: Vec<Sym> = eqs.states.iter().map(|s| s.sym).collect();
    let display = |s: Sym| naming_of(model, &eqs.symbols, style, s);
    // In CAMP-G's form the moduli and sources stay symbols, given their laws first.
    let (rhs, outputs, laws): (Vec<Expr>, Vec<Expr>, Vec<Sym>) = match style {
        Style::Element => (eqs.rhs_full.clone(), eqs.outputs.clone(), Vec::new()),
        Style::Campg => {
            let (rhs, outputs) = (eqs.rhs(), eqs.outputs_kept());
            let mut used: Vec<Sym> = Vec::new();
            for e in rhs.iter().chain(&outputs) {
                e.for_each_sym(&mut |s| {
                    if eqs.laws.contains_key(&s) && !used.contains(&s) {
                        used.push(s);
                    }
                });
            }
            used.sort();
            (rhs, outputs, used)
        }
    };
    // A DAE's algebraic unknowns follow the states in `x`, their residuals the rates in
    // `dx`: ode15s takes them with the mass matrix diag(1…1, 0…0).
    let algebraic: Vec<Sym> = eqs.algebraic.iter().map(|z| z.sym).collect();
    let residuals: Vec<&Expr> = eqs
        .algebraic
        .iter()
        .map(|z| match style {
            Style::Element => &z.residual,
            Style::Campg => &z.residual_kept,
        })
        .collect();
    let parameter_syms: Vec<Sym> = model.parameters.iter().map(|p| p.sym).collect();
    let mut names: Vec<String> = state_syms.iter().map(|s| display(*s)).collect();
    names.extend(model.parameters.iter().map(|p| p.name.clone()));
    names.extend(laws.iter().map(|s| display(*s)));
    names.extend(algebraic.iter().map(|s| display(*s)));
    let ids = unique_identifiers(names.iter().map(String::as_str), RESERVED);
    let id_of: HashMap<Sym, String> = state_syms
        .iter()
        .chain(&parameter_syms)
        .chain(&laws)
        .chain(&algebraic)
        .copied()
        .zip(ids.iter().cloned())
        .collect();
    let first_mode = eqs.symbols.len() as u32;
    let mut modes = Freezer::new(first_mode as usize);
    let rhs: Vec<Expr> = rhs.iter().map(|e| modes.freeze(e)).collect();
    let residuals: Vec<Expr> = residuals.iter().map(|e| modes.freeze(e)).collect();
    let law_values: Vec<Expr> = laws.iter().map(|s| modes.freeze(&eqs.laws[s])).collect();
    let outputs: Vec<Expr> = outputs.iter().map(|e| modes.freeze(e)).collect();
    let stops: Vec<Expr> = eqs.stops.iter().map(|e| modes.freeze(e)).collect();
    let name = |s: Sym| -> String {
        if s == model.time {
            return "t".to_string();
        }
        if s.0 >= first_mode {
            return format!("m({})", s.0 - first_mode + 1);
        }
        if let Some(id) = id_of.get(&s) {
            return id.clone();
        }
        match eqs.symbols.kind(s) {
            SymKind::Constant(c) => format_number(c),
            _ => eqs.symbols.name(s).to_string(),
        }
    };
    let printer = Printer::matlab(&name);
    let n = state_syms.len();
    let header = |out: &mut String, signature: &str, what: &str| {
        let _ = writeln!(
            out,
            "function {signature}\n% {what}\n% {}: generated by bgl {} from its bond graph.",
            facts.name,
            env!("CARGO_PKG_VERSION")
        );
    };
    // Every function of (t, x, p, m) starts by naming the states and parameters.
    let unpack = |out: &mut String| {
        for (i, s) in state_syms.iter().enumerate() {
            let _ = writeln!(
                out,
                "{} = x({});  % {}",
                id_of[s],
                i + 1,
                comment(&display(*s))
            );
        }
        for (k, z) in algebraic.iter().enumerate() {
            let _ = writeln!(
                out,
                "{} = x({});  % {}, an unknown of an algebraic loop",
                id_of[z],
                n + k + 1,
                comment(&display(*z))
            );
        }
        for p in &parameter_syms {
            let _ = writeln!(out, "{0} = p.{0};", id_of[p]);
        }
        for (s, value) in laws.iter().zip(&law_values) {
            let _ = writeln!(out, "{} = {};", id_of[s], printer.print(value));
        }
    };
    let mut files = Vec::new();

    let mut f = String::new();
    header(
        &mut f,
        &format!("dx = {base}_rhs(t, x, p, m)"),
        if algebraic.is_empty() {
            "The state equations: dx = der(x), with the relations' truth m held between events."
        } else {
            "The state equations: dx = der(x) for the states, then each algebraic loop's residual \
             (zero on the solution), with the relations' truth m held between events."
        },
    );
    unpack(&mut f);
    let _ = writeln!(f, "dx = zeros({}, 1);", n + algebraic.len());
    for (i, e) in rhs.iter().chain(&residuals).enumerate() {
        let _ = writeln!(f, "dx({}) = {};", i + 1, printer.print(e));
    }
    f.push_str("end\n");
    files.push((format!("{base}_rhs.m"), f));

    let mut f = String::new();
    header(
        &mut f,
        &format!("y = {base}_outputs(t, x, p, m)"),
        &format!(
            "The outputs, a row: {}.",
            list(facts.outputs.iter().map(|o| o.name.clone()))
        ),
    );
    unpack(&mut f);
    let _ = writeln!(f, "y = zeros(1, {});", outputs.len());
    for (i, e) in outputs.iter().enumerate() {
        let _ = writeln!(f, "y({}) = {};", i + 1, printer.print(e));
    }
    f.push_str("end\n");
    files.push((format!("{base}_outputs.m"), f));

    let relations = &modes.relations;
    let r = relations.len();
    let mut f = String::new();
    header(
        &mut f,
        &format!("[value, isterminal, direction] = {base}_events(t, x, p, m)"),
        "The event functions: each relation's gap, watched in the direction that changes its mode.",
    );
    unpack(&mut f);
    let slopes = peaks(
        &rhs,
        &laws,
        &law_values,
        relations,
        &state_syms,
        &algebraic,
        model.time,
    );
    let _ = writeln!(
        f,
        "value = zeros({0}, 1);\nisterminal = [ones({r}, 1); zeros({1}, 1)];\ndirection = zeros({0}, 1);",
        r + slopes.len(),
        slopes.len()
    );
    for (k, Frozen { op, gap, .. }) in relations.iter().enumerate() {
        // A relation that holds above its edge changes when the gap falls, and back; a
        // gap that starts exactly on the edge (a cable at rest) is taken a hair on the
        // side it leaves from, so that leaving is a crossing ode15s sees.
        let watched = match op {
            CmpOp::Gt | CmpOp::Ge => "-1, 1",
            CmpOp::Lt | CmpOp::Le => "1, -1",
            CmpOp::Eq | CmpOp::Ne => "0, 0",
        };
        let _ = writeln!(
            f,
            "direction({0}) = bgl_if(m({0}), {watched});\nvalue({0}) = {1} - direction({0})*realmin;",
            k + 1,
            printer.print(gap)
        );
    }
    // Then, not ending the integration, each gap's rate where the gap varies in time of
    // itself: where it is zero the gap peaks, and may have crossed its edge and come
    // back within one step (the driver looks).
    for (j, slope) in slopes.iter().enumerate() {
        let _ = writeln!(f, "value({}) = {};", r + j + 1, printer.print(slope));
    }
    f.push_str("end\n");
    files.push((format!("{base}_events.m"), f));

    // The step bound and the tables' corners follow from the parameters alone: functions
    // of `p`, over the right-hand sides with the laws put in.
    let parameters_of = |out: &mut String| {
        for p in &parameter_syms {
            let _ = writeln!(out, "{0} = p.{0};", id_of[p]);
        }
    };
    let is_constant = |s: &Sym| {
        parameter_syms.contains(s) || matches!(eqs.symbols.kind(*s), SymKind::Constant(_))
    };
    let full: Vec<Expr> = rhs
        .iter()
        .chain(&residuals)
        .map(|e| through(e, &laws, &law_values))
        .collect();

    // The largest step: a fraction of the inputs' shortest period, as bgl takes it.
    let mut f = String::new();
    header(
        &mut f,
        &format!("h = {base}_max_step(p)"),
        "The largest step: the experiment's, else a fraction of the inputs' shortest period (inf: none).",
    );
    parameters_of(&mut f);
    match facts.experiment.max_step {
        Some(h) => {
            let _ = writeln!(f, "h = {};", format_number(h));
        }
        None => {
            let (_, rates) = sine_rates(full.iter().enumerate(), model.time, &is_constant);
            let rates: Vec<String> = rates.iter().map(|a| printer.print(a)).collect();
            let _ = writeln!(
                f,
                "rates = abs([{}]);\nh = 2*pi/max([rates(rates < inf), 0])/{};",
                rates.join(", "),
                format_number(STEPS_PER_INPUT_PERIOD)
            );
        }
    }
    f.push_str("end\n");
    files.push((format!("{base}_max_step.m"), f));

    // The corners of tables read in time, from the parameters as set (a table read at
    // `time - delay` moves with `delay`).
    let mut f = String::new();
    header(
        &mut f,
        &format!("c = {base}_corners(p)"),
        "Where tables read in time have corners, in increasing order: each ends a segment of the integration.",
    );
    parameters_of(&mut f);
    let (tables, lines) = time_tables(full.iter(), model.time, &is_constant);
    let corners: Vec<String> = tables
        .iter()
        .zip(lines.chunks(2))
        .map(|(xs, line)| {
            let xs = list(xs.iter().map(|x| format_number(*x)));
            let (a, c) = (printer.print(&line[0]), printer.print(&line[1]));
            format!("([{xs}] - ({c}))/({a})")
        })
        .collect();
    let _ = writeln!(
        f,
        "c = [{}];\nc = unique(c(isfinite(c)));",
        corners.join(", ")
    );
    f.push_str("end\n");
    files.push((format!("{base}_corners.m"), f));

    let mut f = String::new();
    header(
        &mut f,
        &format!("[m, gap] = {base}_modes(t, x, p)"),
        "Each relation's truth at (t, x); one exactly on its edge takes its value a little ahead.",
    );
    let _ = writeln!(
        f,
        "m = zeros({r}, 1);\nlive = zeros({r}, 1);\ngap = zeros({r}, 1);"
    );
    let _ = writeln!(f, "for pass = 1:2\n  [gap, live] = relations(t, x, p);");
    let _ = writeln!(
        f,
        "  h = 1e-9*max(1, abs(t));\n  dx = {base}_rhs(t, x, p, m);{}\n  [~, ahead] = relations(t + h, x + h*dx, p);\n  m = live;\n  m(gap == 0) = ahead(gap == 0);\nend\nend\n",
        // The residuals are no rates: the algebraic unknowns are held.
        if algebraic.is_empty() {
            String::new()
        } else {
            format!("\n  dx({}:end) = 0;", n + 1)
        }
    );
    let _ = writeln!(f, "function [gap, live] = relations(t, x, p)");
    // A relation's own arguments may hold relations (rare): those read `m`, the live
    // values found so far.
    let _ = writeln!(f, "m = zeros({r}, 1);");
    unpack(&mut f);
    let _ = writeln!(f, "gap = zeros({r}, 1);\nlive = zeros({r}, 1);");
    for (k, Frozen { gap, live, .. }) in relations.iter().enumerate() {
        let _ = writeln!(f, "gap({}) = {};", k + 1, printer.print(gap));
        let _ = writeln!(
            f,
            "live({0}) = {1};\nm({0}) = live({0});",
            k + 1,
            printer.print(live)
        );
    }
    f.push_str("end\n");
    files.push((format!("{base}_modes.m"), f));

    let mut f = String::new();
    header(
        &mut f,
        &format!("p = {base}_parameters(p)"),
        "The parameters: the defaults, or those given in p; bound ones follow the others.",
    );
    let _ = writeln!(f, "if nargin < 1\n  p = struct();\nend");
    let param_name = |s: Sym| -> String {
        match id_of.get(&s) {
            Some(id) if parameter_syms.contains(&s) => format!("p.{id}"),
            _ => name(s),
        }
    };
    let param_printer = Printer::matlab(&param_name);
    for (p, fact) in model.parameters.iter().zip(&facts.parameters) {
        let id = &id_of[&p.sym];
        let doc = p
            .doc
            .as_deref()
            .map(|d| format!("  % {}", comment(d)))
            .unwrap_or_default();
        if fact.free {
            let _ = writeln!(
                f,
                "if ~isfield(p, '{id}')\n  p.{id} = {};{doc}\nend",
                format_number(fact.value)
            );
        } else {
            let _ = writeln!(f, "p.{id} = {};{doc}", param_printer.print(&p.binding));
        }
    }
    f.push_str("end\n");
    files.push((format!("{base}_parameters.m"), f));

    let mut f = String::new();
    header(
        &mut f,
        &format!("x0 = {base}_start(p)"),
        "The start values of the states.",
    );
    for p in &parameter_syms {
        let _ = writeln!(f, "{0} = p.{0};", id_of[p]);
    }
    let _ = writeln!(f, "x0 = zeros({}, 1);", n + algebraic.len());
    for (i, e) in facts.starts.iter().enumerate() {
        let _ = writeln!(f, "x0({}) = {};", i + 1, printer.print(e));
    }
    // Where the algebraic unknowns start at the defaults, as bgl settles them: the guess
    // the driver settles them from at the parameters it runs with.
    for (k, z) in facts.algebraic_starts().iter().enumerate() {
        let _ = writeln!(f, "x0({}) = {};", n + k + 1, format_number(*z));
    }
    f.push_str("end\n");
    files.push((format!("{base}_start.m"), f));
    if !algebraic.is_empty() {
        files.push((format!("{base}_settle.m"), settle(&base, n)));
        files.push((format!("{base}_slope.m"), slope(&base, n)));
    }

    if !stops.is_empty() {
        let mut f = String::new();
        header(
            &mut f,
            &format!("s = {base}_stopped(t, x, p, m)"),
            "Whether a `stop when` condition holds.",
        );
        unpack(&mut f);
        let conditions: Vec<String> = stops
            .iter()
            .map(|e| format!("({})", printer.print(e)))
            .collect();
        let _ = writeln!(f, "s = {};\nend", conditions.join(" || "));
        files.push((format!("{base}_stopped.m"), f));
    }

    // Dense matrices are what MATLAB's linear tools take; past a few hundred states they
    // cost more than the rest of the export together.
    let linear = (n <= LINEAR_STATES && algebraic.is_empty()).then(|| linearize(a, Style::Element));
    if let Some(Ok(linear)) = linear {
        if !linear.nonlinear {
            let mut f = String::new();
            header(
                &mut f,
                &format!("[A, B, C, D] = {base}_linear(p)"),
                &format!(
                    "x' = A x + B u, y = C x + D u; inputs u: {}; outputs y: {}.",
                    list(linear.inputs.iter().cloned()),
                    list(linear.outputs.iter().cloned())
                ),
            );
            for p in &parameter_syms {
                let _ = writeln!(f, "{0} = p.{0};", id_of[p]);
            }
            for (label, matrix, columns) in [
                ("A", &linear.a, n),
                ("B", &linear.b, linear.inputs.len()),
                ("C", &linear.c, n),
                ("D", &linear.d, linear.inputs.len()),
            ] {
                let _ = writeln!(f, "{label} = zeros({}, {columns});", matrix.len());
                for (i, row) in matrix.iter().enumerate() {
                    for (j, e) in row.iter().enumerate().filter(|(_, e)| !e.is_zero()) {
                        let _ =
                            writeln!(f, "{label}({}, {}) = {};", i + 1, j + 1, printer.print(e));
                    }
                }
            }
            f.push_str("end\n");
            files.push((format!("{base}_linear.m"), f));
        }
    }

    files.push(("bgl_if.m".to_string(), BGL_IF.to_string()));
    files.push(("bgl_table.m".to_string(), BGL_TABLE.to_string()));
    files.push(("bgl_crossing.m".to_string(), BGL_CROSSING.to_string()));
    files.push((
        "bgl_missed_crossing.m".to_string(),
        BGL_MISSED_CROSSING.to_string(),
    ));
    files.push((
        format!("run_{base}.m"),
        driver(facts, &base, relations, !stops.is_empty(), algebraic.len()),
    ));
    files
}

/// `e` with CAMP-G's law symbols replaced by their laws, to the end.
fn through(e: &Expr, laws: &[Sym], values: &[Expr]) -> Expr {
    let mut e = e.clone();
    for _ in 0..=laws.len() {
        let next = e.substitute(&|s| laws.iter().position(|l| *l == s).map(|i| values[i].clone()));
        if next == e {
            break;
        }
        e = next;
    }
    e
}

/// The rate in time of each relation's gap that varies in time of itself, along the
/// trajectory of `rhs` (over `states`), after the relations' own gaps as event functions.
/// A gap that reads an algebraic loop's unknown has no rate in these terms: it is not
/// watched.
fn peaks(
    rhs: &[Expr],
    laws: &[Sym],
    values: &[Expr],
    relations: &[Frozen],
    states: &[Sym],
    algebraic: &[Sym],
    time: Sym,
) -> Vec<Expr> {
    let full: Vec<Expr> = rhs.iter().map(|e| through(e, laws, values)).collect();
    let rate = |s: Sym| states.iter().position(|x| *x == s).map(|i| &full[i]);
    relations
        .iter()
        .map(|r| through(&r.gap, laws, values))
        .filter(|gap| gap.depends_on(time) && !algebraic.iter().any(|z| gap.depends_on(*z)))
        .map(|gap| gap_rate(&gap, time, &rate))
        .collect()
}

/// `x = NAME_settle(t, x, p, m)`: Newton's method on a DAE's residuals for its algebraic
/// unknowns, after the `n` states in `x`.
fn settle(base: &str, n: usize) -> String {
    format!(
        "function x = {base}_settle(t, x, p, m)
% The algebraic loops' unknowns, x({first}:end), settled at (t, x) in the modes m: Newton's
% method with a difference-quotient Jacobian, each step halved while the residuals grow.
% generated by bgl {version}.
n = {n};
for iteration = 1:100
  r = {base}_rhs(t, x, p, m);
  g = r(n + 1:end);
  if all(g == 0), return; end
  J = zeros(numel(g));
  for k = 1:numel(g)
    y = x;
    h = sqrt(eps)*max(1, abs(x(n + k)));
    y(n + k) = y(n + k) + h;
    r = {base}_rhs(t, y, p, m);
    J(:, k) = (r(n + 1:end) - g)/h;
  end
  dz = -(J \\ g);
  step = 1;
  while true
    y = x;
    y(n + 1:end) = x(n + 1:end) + step*dz;
    r = {base}_rhs(t, y, p, m);
    if step < 1e-10 || (all(isfinite(r(n + 1:end))) && norm(r(n + 1:end)) < norm(g)), break; end
    step = step/2;
  end
  x = y;
  if norm(step*dz) <= 1e-12*(1 + norm(x(n + 1:end))), return; end
end
error('{base}: the algebraic loops do not settle at t = %g', t);
end
",
        first = n + 1,
        version = env!("CARGO_PKG_VERSION"),
    )
}

/// `d = NAME_slope(t, x, p, m)`: the rate of every variable of a DAE, its unknowns' as they
/// follow the states (IDA's first step takes them as given).
fn slope(base: &str, n: usize) -> String {
    format!(
        "function d = {base}_slope(t, x, p, m)
% The rate of every variable at (t, x): the states' from the right-hand side, the
% algebraic loops' unknowns' as they follow them (a difference quotient of their settled
% values a moment later). Generated by bgl {version}.
n = {n};
d = {base}_rhs(t, x, p, m);
d(n + 1:end) = 0;
h = sqrt(eps)*max(1, abs(t));
y = {base}_settle(t + h, x + h*d, p, m);
d(n + 1:end) = (y(n + 1:end) - x(n + 1:end))/h;
end
",
        version = env!("CARGO_PKG_VERSION"),
    )
}

fn driver(
    facts: &Facts,
    base: &str,
    relations: &[Frozen],
    stops: bool,
    algebraic: usize,
) -> String {
    let x = &facts.experiment;
    let n = facts.states.len();
    let dae = algebraic > 0;
    // A DAE's unknowns are settled wherever the run starts afresh; its rates are the mass
    // matrix's rows of the right-hand side.
    let settle_at = |time: &str, state: &str| {
        if dae {
            format!(
                "\n{state} = {base}_settle({time}, {state}, p, m);\n[m, gap] = {base}_modes({time}, {state}, p);"
            )
        } else {
            String::new()
        }
    };
    // Every variable's rate where a segment starts, which IDA needs consistent: the
    // states' from the right-hand side, and for a DAE its unknowns' as they follow them.
    let slope = if dae {
        format!("\n  slope = @(tt, xx) {base}_slope(tt, xx, p, m);")
    } else {
        "\n  slope = f;".to_string()
    };
    let after = |direction: f64| {
        list(
            relations
                .iter()
                .map(|r| (r.op.after_crossing(direction) as u8).to_string()),
        )
    };
    let names =
        |v: &mut dyn Iterator<Item = &str>| list(v.map(|n| format!("'{}'", n.replace('\'', "''"))));
    let mut out = String::new();
    let _ = writeln!(
        out,
        "% run_{base}: simulates {} with ode15s from event to event, as `bgl simulate` does,\n\
         % and plots it; generated by bgl {}.\n\
         % Leaves t (a column), x (the states in bgl's order, a row per time) and y (the\n\
         % outputs). Set tstop, rtol or p (from {base}_parameters) in the workspace first\n\
         % to change them; set plotfile to save the plot instead of showing it.\n\
         if ~exist('tstop', 'var'), tstop = {}; end\n\
         if ~exist('p', 'var'), p = {base}_parameters(); end\n\
         if ~exist('rtol', 'var'), rtol = {}; end\n\
         t0 = {};\n\
         interval = {};\n\
         nx = {};  % the states: the first of each row of x{}\n\
         relations = {};\n\
         corners = {base}_corners(p);  % where tables in time have corners: the solver starts afresh there\n\
         rising = [{}];  % each relation's truth after its gap rises through zero\n\
         falling = [{}];\n\
         states = {{{}}};\n\
         outputs = {{{}}};\n",
        facts.name,
        env!("CARGO_PKG_VERSION"),
        format_number(x.stop),
        format_number(x.rtol),
        format_number(x.start),
        format_number(x.interval),
        n,
        if dae {
            ", the algebraic loops' unknowns after them"
        } else {
            ""
        },
        relations.len(),
        after(1.0),
        after(-1.0),
        names(&mut facts.states.iter().map(|s| s.name.as_str())),
        names(&mut facts.outputs.iter().map(|s| s.name.as_str())),
    );
    // Whether a `stop when` holds at (time, state).
    let stopped = |time: &str, state: &str| {
        if stops {
            format!("{base}_stopped({time}, {state}, p, m)")
        } else {
            "false".to_string()
        }
    };
    let _ = write!(
        out,
        "grid = t0 + interval*(0:floor((tstop - t0)/interval*(1 + 1e-12)));
if tstop - grid(end) > 1e-12*max(1, abs(tstop)), grid(end + 1) = tstop; end
grid = grid(:);
x0 = {base}_start(p);
[m, gap] = {base}_modes(t0, x0, p);{settle_start}
options = odeset('RelTol', rtol, 'AbsTol', rtol*1e-3);{mass}
% No step longer than a fraction of the inputs' period: a solver whose variables are at
% rest at both ends of a long step sees nothing of a crest between them.
hmax = {base}_max_step(p);
if hmax < inf, options = odeset(options, 'MaxStep', hmax); end
% A relation exactly on its edge at the start (a cable at rest) takes the side the run
% leaves it to: its truth a moment later.
if any(gap == 0) && nx > 0
  h = 1e-9*interval;
  f = @(tt, xx) {base}_rhs(tt, xx, p, m);{slope}
  [~, xs] = ode15s(f, [t0; t0 + h/2; t0 + h], x0, odeset(options, 'InitialSlope', slope(t0, x0)));
  ahead = {base}_modes(t0 + h, xs(end, :).', p);
  m(gap == 0) = ahead(gap == 0);
end
tc = t0; xc = x0;
t = t0; x = x0.'; y = {base}_outputs(t0, x0, p, m);
done = 1;  % the last grid time written
if nx == 0  % no states: the outputs on the grid, in the modes that hold at each time
  for k = 2:numel(grid)
    s = grid(k);
    m = {base}_modes(s, x0, p);{settle_s}
    ends = {stopped_at};
    if ends
      % Where the stop first holds, by bisection in time.
      lo = grid(k - 1);
      while s - lo > 1e-13*max(1, abs(s))
        mid = (lo + s)/2;
        m = {base}_modes(mid, x0, p);{settle_mid}
        if {stopped_mid}, s = mid; else lo = mid; end
      end
      m = {base}_modes(s, x0, p);{settle_s}
    end
    t(end + 1, 1) = s; y(end + 1, :) = {base}_outputs(s, x0, p, m);
    if ends, break; end
  end
  x = zeros(numel(t), 0);
  done = numel(grid);
end
while done < numel(grid)
  f = @(tt, xx) {base}_rhs(tt, xx, p, m);{slope}
  % A consistent initial slope: Octave's ode15s is an implicit method that needs one.
  opts = odeset(options, 'InitialSlope', slope(tc, xc));
  if ~isempty(m)
    opts = odeset(opts, 'Events', @(tt, xx) {base}_events(tt, xx, p, m));
  end
  % A grid time where the last event fell (to rounding) is written from there.
  if abs(grid(done + 1) - tc) <= 1e-9*max(1, abs(tc))
    done = done + 1;
    t(end + 1, 1) = grid(done); x(end + 1, :) = xc.'; y(end + 1, :) = {base}_outputs(tc, xc, p, m);
    if done == numel(grid), break; end
  end
  span = [tc; grid(done + 1:end)];
  % The next corner of a table in time ends the segment, as an event would: a step
  % across it would be predicted from before it (and miss a pulse that starts there).
  corner = corners(find(corners > tc + 1e-12*max(1, abs(tc)), 1));
  if ~isempty(corner) && corner < span(end)
    span = [span(span < corner); corner];
  else
    corner = inf;
  end
  if numel(span) == 2, span = [tc; (tc + span(2))/2; span(2)]; end
  % Octave's ode15s looks at the event functions only at the output times asked for:
  % with a largest step, times that far apart too.
  if hmax < inf
    fine = (tc + hmax:hmax:span(end)).';
    if ~isempty(fine)
      near = interp1(span, span, fine, 'nearest');
      span = sort([span; fine(abs(fine - near) > 1e-3*hmax)]);
    end
  end
  [tt, xx, te, xe, ie] = ode15s(f, span, xc, opts);
  % Events past the relations' gaps are the peaks of gaps in time.
  ie = ie(:); peak = find(ie > relations); tp = te(peak); xp = xe(peak, :);
  xe = xe(ie <= relations, :); te = te(ie <= relations); ie = ie(ie <= relations);
  flip = 0;
  % The first event: Octave's ode15s may go on past a terminal one and report more.
  if isempty(ie)
    te = inf;
  else
    first = abs(te - te(1)) <= 1e-12*max(1, abs(te(1)));
    ie = ie(first); xe = xe(find(first, 1), :); te = te(1);
    % Octave places an event by interpolating between two output times, which can miss
    % it by 1e-5 of the time (or, with two crossings between them, take the wrong one):
    % regula falsi on the gap from the last row before it to the event, else to the
    % next output time, places it to rounding.
    % (Octave may report one where the segment starts: then from there.)
    before = max([find(tt < te, 1, 'last'); 1]);
    if te >= tt(before)
      events = @(tt, xx) {base}_events(tt, xx, p, m);
      [tr, xr, found] = bgl_crossing(f, slope, events, ie(1), tt(before), xx(before, :).', te, [], options);
      later = span(find(span > te, 1));
      if ~found && ~isempty(later)
        [tr, xr, found] = bgl_crossing(f, slope, events, ie(1), tt(before), xx(before, :).', later, [], options);
      end
      if found, te = tr; xe = xr.'; end
    end
  end
  % No event before the corner: the segment ends there all the same.
  if isinf(te) && ~isinf(corner)
    te = corner; xe = xx(end, :); ie = [];
  end
  % A gap that peaked before the event may have crossed its edge and come back unseen
  % within a step: then the segment ends where it first crossed.
  [tp, order] = sort(tp); xp = xp(order, :);
  for q = find(tp(:).' < te)
    [tm, xm, k, value] = bgl_missed_crossing(f, slope, @(tt, xx) {base}_events(tt, xx, p, m), @(tt, xx) {base}_modes(tt, xx, p), m, [tc; tt], [xc.'; xx], tp(q), xp(q, :).', options);
    if k > 0 && tm > tc
      te = tm; xe = xm.'; ie = []; flip = k;
      break;
    end
  end
  % Rows at grid times before the event (ode15s may return one beyond it); one at the
  % event itself is written from there, after it, as bgl writes it.
  for k = 1:numel(tt)
    g = find(abs(grid - tt(k)) <= 1e-9*max(1, abs(tt(k))));
    if ~isempty(g) && g > done && (isinf(te) || tt(k) < te - 1e-9*max(1, abs(te)))
      t(end + 1, 1) = grid(g); x(end + 1, :) = xx(k, :);
      y(end + 1, :) = {base}_outputs(tt(k), xx(k, :).', p, m);
      done = g;
    end
  end
  if isinf(te), break; end
  tc = te; xc = xe(:);
  [~, ~, watched] = {base}_events(tc, xc, p, m);
  for k = ie(:).'
    if watched(k) > 0, m(k) = rising(k); else m(k) = falling(k); end
  end
  if flip > 0, m(flip) = value; end{settle_c}
  if {stopped_c}
    t(end + 1, 1) = tc; x(end + 1, :) = xc.'; y(end + 1, :) = {base}_outputs(tc, xc, p, m);
    break;
  end
end
x = x(:, 1:nx);  % the states{strip}
if exist('plotfile', 'var')
  figure('visible', 'off');
else
  figure;
end
plot(t, x);
xlabel('time');
legend(states);
title('{name}');
if exist('plotfile', 'var'), print('-dsvg', plotfile); end
",
        name = facts.name,
        stopped_at = stopped("s", "x0"),
        stopped_mid = stopped("mid", "x0"),
        stopped_c = stopped("tc", "xc"),
        settle_start = settle_at("t0", "x0"),
        mass = if dae {
            format!("\nmass = blkdiag(eye({n}), zeros({algebraic}));\noptions = odeset(options, 'Mass', mass);")
        } else {
            String::new()
        },
        slope = slope,
        settle_s = settle_at("s", "x0").replace('\n', "\n    "),
        settle_mid = settle_at("mid", "x0").replace('\n', "\n        "),
        settle_c = settle_at("tc", "xc").replace('\n', "\n  "),
        strip = if dae { ", without the algebraic unknowns" } else { "" },
    );
    out
}

const BGL_IF: &str = "function r = bgl_if(c, a, b)
% bgl's `if c then a else b`, for the functions bgl exports.
if c
  r = a;
else
  r = b;
end
end
";

const BGL_TABLE: &str = "function v = bgl_table(xs, ys, steps, x)
% Interpolation in a table as bgl does it: linear inside, the end values outside; steps
% gives the slope table's form (constant on each segment, zero outside). An x given twice
% is a jump: the value at it is the one after.
n = numel(xs);
if isnan(x)
  v = x;
  return;
end
if ~steps
  if x <= xs(1), v = ys(1); return; end
  if x >= xs(n), v = ys(n); return; end
elseif x < xs(1) || x >= xs(n)
  v = 0;
  return;
end
i = find(xs <= x, 1, 'last');
i = min(max(i, 1), n - 1);
if steps
  v = ys(i);
else
  v = ys(i) + (x - xs(i))/(xs(i + 1) - xs(i))*(ys(i + 1) - ys(i));
end
end
";

const BGL_MISSED_CROSSING: &str =
    "function [te, xe, k, value] = bgl_missed_crossing(f, slope, events, modes, m, tt, xx, tp, xp, options)
% Whether a relation turned and turned back unseen within a step, before the peak
% (tp, xp) of a gap: k is the first relation that disagrees with its mode m there (0 if
% none), value its truth there, te and xe the time and state where it first turned,
% found between the last row of (tt, xx) before the peak where it still agreed and the
% peak.
[now, g] = modes(tp, xp);
k = find(now(:) ~= m(:) & g(:) ~= 0, 1);
te = tp; xe = xp; value = 0;
if isempty(k)
  k = 0;
  return;
end
value = now(k);
j = find(tt < tp, 1, 'last');
while j > 1 && disagrees(tt(j), xx(j, :).')
  j = j - 1;
end
[te, xe, found] = bgl_crossing(f, slope, events, k, tt(j), xx(j, :).', tp, xp, options);
if ~found, k = 0; end
function d = disagrees(s, x)
  [live, all] = modes(s, x);
  d = live(k) ~= m(k) && all(k) ~= 0;
end
end
";

const BGL_CROSSING: &str =
    "function [te, xe, found] = bgl_crossing(f, slope, events, k, ta, xa, tb, xb, options)
% Where event function k changes sign between ta and tb (xb: the state at tb, or []):
% regula falsi (Illinois, safeguarded by bisection), the state at each time by ode15s from (ta, xa).
% found is false (te = tb) when the function has the same sign at both ends.
if isempty(xb), xb = state(tb); end
a = ta; ga = gap(ta, xa);
b = tb; gb = gap(tb, xb);
te = tb; xe = xb;
found = (ga > 0) ~= (gb > 0);
if ~found, return; end
% To 1e-11 of the time: closer, the states of separate integrations differ by more than
% the gap does.
side = 0;
widths = inf(1, 4);  % the bracket's, the last four steps
for iteration = 1:100
  tol = 1e-11*max(1, abs(b));
  if b - a <= tol, break; end
  % Never closer than tol/2 to an end, so that the end regula falsi does not move
  % comes within tol of the one it does; bisection where the bracket has not halved in
  % four steps.
  s = b - gb*(b - a)/(gb - ga);
  if ~(s > a && s < b) || b - a > widths(4)/2, s = (a + b)/2; end
  s = min(max(s, a + tol/2), b - tol/2);
  widths = [b - a, widths(1:3)];
  xs = state(s);
  gs = gap(s, xs);
  if (gs > 0) == (gb > 0)
    b = s; gb = gs; xe = xs;
    if side == 1, ga = ga/2; end
    side = 1;
  else
    a = s; ga = gs;
    if side == -1, gb = gb/2; end
    side = -1;
  end
end
te = b;
function x = state(s)
  % Closer than IDA can step: a step of Euler's, exact to rounding there.
  if abs(s - ta) <= 1e-12*max(1, abs(ta))
    x = xa + (s - ta)*slope(ta, xa);
    return;
  end
  [~, xs] = ode15s(f, [ta; (ta + s)/2; s], xa, odeset(options, 'InitialSlope', slope(ta, xa)));
  x = xs(end, :).';
end
function v = gap(s, x)
  value = events(s, x);
  v = value(k);
end
end
";
