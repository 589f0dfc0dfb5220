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

use super::{unique_identifiers, Facts};
use crate::analysis::linearize;
use crate::equations::{naming_of, Style};
use crate::model::SymKind;
use crate::symbolic::{format_number, simplify, CmpOp, Expr, Printer, Sym};
use rustc_hash::FxHashMap as HashMap;
use std::collections::BTreeMap;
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

/// Relations frozen into mode slots `m(k)`, as [`crate::compile`] freezes them.
struct Modes {
    first: u32,
    relations: Vec<(CmpOp, Expr, Expr)>,
    index: BTreeMap<Expr, usize>,
}

impl Modes {
    fn freeze(&mut self, e: &Expr) -> Expr {
        let inner = e.map_children(&mut |x| self.freeze(x));
        let Expr::Cmp(op, a, b) = &inner else {
            return inner;
        };
        let k = match self.index.get(&inner) {
            Some(&k) => k,
            None => {
                let gap = simplify(&((**a).clone() - (**b).clone()));
                self.relations.push((*op, gap, inner.clone()));
                self.index.insert(inner.clone(), self.relations.len() - 1);
                self.relations.len() - 1
            }
        };
        Expr::Sym(Sym(self.first + k as u32))
    }
}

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
            let mut used: Vec<Sym> = Vec::new();
            for e in eqs.rhs.iter().chain(&eqs.outputs_kept) {
                e.for_each_sym(&mut |s| {
                    if eqs.laws.contains_key(&s) && !used.contains(&s) {
                        used.push(s);
                    }
                });
            }
            used.sort();
            (eqs.rhs.clone(), eqs.outputs_kept.clone(), used)
        }
    };
    let parameter_syms: Vec<Sym> = model.parameters.iter().map(|p| p.sym).collect();
    let mut names: Vec<String> = state_syms.iter().map(|s| display(*s)).collect();
    names.extend(model.parameters.iter().map(|p| p.name.clone()));
    names.extend(laws.iter().map(|s| display(*s)));
    let ids = unique_identifiers(names.iter().map(String::as_str), RESERVED);
    let id_of: HashMap<Sym, String> = state_syms
        .iter()
        .chain(&parameter_syms)
        .chain(&laws)
        .copied()
        .zip(ids.iter().cloned())
        .collect();
    let first_mode = eqs.symbols.len() as u32;
    let mut modes = Modes {
        first: first_mode,
        relations: Vec::new(),
        index: BTreeMap::new(),
    };
    let rhs: Vec<Expr> = rhs.iter().map(|e| modes.freeze(e)).collect();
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
        "The state equations: dx = der(x), with the relations' truth m held between events.",
    );
    unpack(&mut f);
    let _ = writeln!(f, "dx = zeros({n}, 1);");
    for (i, e) in rhs.iter().enumerate() {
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
    let _ = writeln!(
        f,
        "value = zeros({r}, 1);\nisterminal = ones({r}, 1);\ndirection = zeros({r}, 1);"
    );
    for (k, (op, gap, _)) in relations.iter().enumerate() {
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
    f.push_str("end\n");
    files.push((format!("{base}_events.m"), f));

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
        "  h = 1e-9*max(1, abs(t));\n  dx = {base}_rhs(t, x, p, m);\n  [~, ahead] = relations(t + h, x + h*dx, p);\n  m = live;\n  m(gap == 0) = ahead(gap == 0);\nend\nend\n"
    );
    let _ = writeln!(f, "function [gap, live] = relations(t, x, p)");
    // A relation's own arguments may hold relations (rare): those read `m`, the live
    // values found so far.
    let _ = writeln!(f, "m = zeros({r}, 1);");
    unpack(&mut f);
    let _ = writeln!(f, "gap = zeros({r}, 1);\nlive = zeros({r}, 1);");
    for (k, (_, gap, live)) in relations.iter().enumerate() {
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
    let _ = writeln!(f, "x0 = zeros({n}, 1);");
    for (i, e) in facts.starts.iter().enumerate() {
        let _ = writeln!(f, "x0({}) = {};", i + 1, printer.print(e));
    }
    f.push_str("end\n");
    files.push((format!("{base}_start.m"), f));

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
    let linear = (n <= LINEAR_STATES).then(|| linearize(a, Style::Element));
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
    files.push((
        "bgl_refine_event.m".to_string(),
        BGL_REFINE_EVENT.to_string(),
    ));
    files.push((
        format!("run_{base}.m"),
        driver(facts, &base, relations, !stops.is_empty()),
    ));
    files
}

fn driver(facts: &Facts, base: &str, relations: &[(CmpOp, Expr, Expr)], stops: bool) -> String {
    let x = &facts.experiment;
    let after = |direction: f64| {
        list(
            relations
                .iter()
                .map(|(op, _, _)| (op.after_crossing(direction) as u8).to_string()),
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
        after(1.0),
        after(-1.0),
        names(&mut facts.states.iter().map(|s| s.name.as_str())),
        names(&mut facts.outputs.iter().map(|s| s.name.as_str())),
    );
    let stopped = if stops {
        format!("{base}_stopped(tc, xc, p, m)")
    } else {
        "false".to_string()
    };
    let _ = write!(
        out,
        "grid = t0 + interval*(0:floor((tstop - t0)/interval*(1 + 1e-12)));
if tstop - grid(end) > 1e-12*max(1, abs(tstop)), grid(end + 1) = tstop; end
grid = grid(:);
x0 = {base}_start(p);
[m, gap] = {base}_modes(t0, x0, p);
options = odeset('RelTol', rtol, 'AbsTol', rtol*1e-3);
% A relation exactly on its edge at the start (a cable at rest) takes the side the run
% leaves it to: its truth a moment later.
if any(gap == 0)
  h = 1e-9*interval;
  f = @(tt, xx) {base}_rhs(tt, xx, p, m);
  [~, xs] = ode15s(f, [t0; t0 + h/2; t0 + h], x0, odeset(options, 'InitialSlope', f(t0, x0)));
  ahead = {base}_modes(t0 + h, xs(end, :).', p);
  m(gap == 0) = ahead(gap == 0);
end
tc = t0; xc = x0;
t = t0; x = x0.'; y = {base}_outputs(t0, x0, p, m);
done = 1;  % the last grid time written
while done < numel(grid)
  f = @(tt, xx) {base}_rhs(tt, xx, p, m);
  % A consistent initial slope: Octave's ode15s is an implicit method that needs one.
  opts = odeset(options, 'InitialSlope', f(tc, xc));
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
  if numel(span) == 2, span = [tc; (tc + span(2))/2; span(2)]; end
  [tt, xx, te, xe, ie] = ode15s(f, span, xc, opts);
  % The first event: Octave's ode15s may go on past a terminal one and report more.
  if isempty(ie)
    te = inf;
  else
    first = abs(te - te(1)) <= 1e-12*max(1, abs(te(1)));
    ie = ie(first); xe = xe(find(first, 1), :); te = te(1);
    % Octave places an event by interpolating between two steps, which can miss it by
    % 1e-5 of the time: the secant method on the gap, integrating from the last row
    % before it, places it to rounding.
    before = find(tt < te, 1, 'last');
    if ~isempty(before) && te > tt(before)
      [te, xe] = bgl_refine_event(f, @(tt, xx) {base}_events(tt, xx, p, m), ie(1), tt(before), xx(before, :).', te, options);
    end
  end
  % Rows at grid times up to the event (ode15s may return one beyond it).
  for k = 1:numel(tt)
    g = find(abs(grid - tt(k)) <= 1e-9*max(1, abs(tt(k))));
    if ~isempty(g) && g > done && tt(k) <= te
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
  if {stopped}
    t(end + 1, 1) = tc; x(end + 1, :) = xc.'; y(end + 1, :) = {base}_outputs(tc, xc, p, m);
    break;
  end
end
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

const BGL_REFINE_EVENT: &str =
    "function [te, xe] = bgl_refine_event(f, events, k, ta, xa, te, options)
% The time where event function k crosses zero, near te, integrating f from (ta, xa)
% by ode15s: the secant method, to rounding. Returns the time and the state there.
xe = state(te);
g1 = gap(te, xe);
s0 = te - 1e-3*(te - ta);
g0 = gap(s0, state(s0));
s1 = te;
for iteration = 1:30
  if g1 == g0, break; end
  s2 = s1 - g1*(s1 - s0)/(g1 - g0);
  s2 = min(max(s2, ta), te + (te - ta));
  s0 = s1; g0 = g1;
  s1 = s2; xe = state(s1); g1 = gap(s1, xe);
  if abs(s1 - s0) <= 1e-14*max(1, abs(s1)), break; end
end
te = s1;
function x = state(s)
  if s == ta
    x = xa;
    return;
  end
  [~, xs] = ode15s(f, [ta; (ta + s)/2; s], xa, odeset(options, 'InitialSlope', f(ta, xa)));
  x = xs(end, :).';
end
function v = gap(s, x)
  value = events(s, x);
  v = value(k);
end
end
";
