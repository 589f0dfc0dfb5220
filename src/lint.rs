//! Warnings about a model that is valid but likely wrong: a parameter nothing reads, a
//! storage element with a capacity or inertia that is not positive, a resistor that
//! gives power or whose flow is its effort divided by zero, a transformer or gyrator of
//! modulus zero; and the checks, watched during
//! a run, that each table is read inside its points.

use crate::causality::Causality;
use crate::diagnostics::{code, Diagnostic};
use crate::graph::{ElementKind, LawForm};
use crate::model::Model;
use crate::source::FileId;
use crate::symbolic::{format_number, simplify, Expr, Func, Sym};
use crate::syntax::ast;
use std::collections::HashSet;

/// The model's warnings; only what the model in `file` declares itself (not a library's
/// or a component's).
pub fn lint(
    model: &Model,
    causality: &Causality,
    tree: &ast::Model,
    file: FileId,
) -> Vec<Diagnostic> {
    let mut warnings = unused(model, tree, file);
    warnings.extend(moduli(model, causality, file, &[]));
    warnings.extend(jumps(model, file));
    warnings
}

/// The moduli made unphysical by parameters set for a run (`--set m=0`), which the
/// model's own values are not: the warnings [`lint`] gives the model as written, for
/// the values of this run.
pub fn moduli_as_set(
    model: &Model,
    causality: &Causality,
    file: FileId,
    overrides: &[(usize, f64)],
) -> Vec<Diagnostic> {
    if overrides.is_empty() {
        return Vec::new();
    }
    let written = moduli(model, causality, file, &[]);
    moduli(model, causality, file, overrides)
        .into_iter()
        .filter(|d| !written.iter().any(|w| w.message == d.message))
        .map(|d| d.note("with the parameters as set for this run"))
        .collect()
}

/// A model without states or outputs: a run would show time alone, since the columns
/// are the states and the outputs (a resistive divider's currents are not among them).
pub fn nothing_to_show(model: &Model, states: usize) -> Option<Diagnostic> {
    if states > 0 || !model.outputs.is_empty() {
        return None;
    }
    let g = &model.graph;
    // A resistor's if there is one: what a network of them is built to find.
    let elements = || g.nodes().map(|n| g.node(n));
    let element = elements()
        .find(|n| n.element() == Some(crate::graph::ElementKind::R))
        .or_else(|| elements().find(|n| n.element().is_some()))
        .map_or("r", |n| n.name.as_str());
    Some(
        Diagnostic::warning(
            code::NOTHING_TO_SHOW,
            format!(
                "`{}` has no states and no outputs: a run's columns would be time alone",
                model.name
            ),
        )
        .primary(
            model.name_span,
            "nothing here changes in time or is an output",
        )
        .help(format!(
            "declare what you want to see as an output: `output Real i = {element}.f;` (its \
             flow) or `{element}.e` (its effort)"
        )),
    )
}

/// The names `der(…)` is taken of in the model's own statements.
fn rates_taken(tree: &ast::Model) -> HashSet<String> {
    fn visit(e: &ast::Expr, names: &mut HashSet<String>) {
        match &e.kind {
            ast::ExprKind::Call(f, args) => {
                if let [ast::Expr {
                    kind: ast::ExprKind::Name(path),
                    ..
                }] = &args[..]
                {
                    if f.name == "der" {
                        names.insert(ast::dotted(path));
                    }
                }
                args.iter().for_each(|a| visit(a, names));
            }
            ast::ExprKind::Neg(a) | ast::ExprKind::Not(a) => visit(a, names),
            ast::ExprKind::Binary(_, a, b) => {
                visit(a, names);
                visit(b, names);
            }
            ast::ExprKind::If(c, a, b) => {
                visit(c, names);
                visit(a, names);
                visit(b, names);
            }
            ast::ExprKind::Number(_) | ast::ExprKind::Name(_) | ast::ExprKind::BondVar(..) => {}
        }
    }
    let mut names = HashSet::new();
    let args = |args: &[ast::Argument], names: &mut HashSet<String>| {
        args.iter().for_each(|a| visit(&a.value, names))
    };
    for st in &tree.statements {
        match st {
            ast::Statement::Element(e) => args(&e.args, &mut names),
            ast::Statement::State(x) => args(&x.args, &mut names),
            ast::Statement::Output(o) | ast::Statement::Input(o) => visit(&o.value, &mut names),
            ast::Statement::Der(d) => visit(&d.value, &mut names),
            ast::Statement::StopWhen(x) => visit(&x.condition, &mut names),
            ast::Statement::Assert(x) => visit(&x.condition, &mut names),
            _ => {}
        }
    }
    names
}

/// Parameters, inputs and tables that no law, start value, output, state, limit, stop
/// condition, setting or other parameter reads.
fn unused(model: &Model, tree: &ast::Model, file: FileId) -> Vec<Diagnostic> {
    let mut read: HashSet<Sym> = HashSet::new();
    let mut tables: HashSet<String> = HashSet::new();
    let mut visit = |e: &crate::symbolic::Expr| {
        e.for_each_sym(&mut |s| {
            read.insert(s);
        });
        e.for_each_table(&mut |t, _| {
            // `der(interp(t, time))` reads `t` through its slopes.
            tables.insert(t.declared_name().to_string());
        });
    };
    let g = &model.graph;
    for n in g.nodes() {
        if let Some(law) = g.node(n).law() {
            visit(&law.value);
            law.start.iter().for_each(&mut visit);
        }
    }
    model.parameters.iter().for_each(|p| visit(&p.binding));
    model
        .outputs
        .iter()
        .chain(&model.inputs)
        .for_each(|o| visit(&o.value));
    for s in &model.aux_states {
        visit(&s.start);
        visit(&s.derivative);
    }
    model.stops.iter().for_each(|s| visit(&s.condition));
    model.limits.iter().for_each(|l| visit(&l.condition));
    let x = &model.experiment;
    for setting in [&x.start, &x.stop, &x.interval, &x.tolerance, &x.max_step]
        .into_iter()
        .flatten()
    {
        visit(&setting.value);
    }
    let own = |span: crate::source::Span, name: &str| span.file == file && !name.contains('.');
    let mut warnings: Vec<Diagnostic> = model
        .parameters
        .iter()
        .filter(|p| own(p.span, &p.name) && !read.contains(&p.sym))
        .map(|p| {
            Diagnostic::warning(
                code::UNUSED,
                format!("parameter `{}` is never used", p.name),
            )
            .primary(p.span, "declared here, read nowhere")
            .help("use it in a law, or remove it")
        })
        .collect();
    // `der(road)` is the rate of the input's expression, in which `road` itself is gone.
    let rates = rates_taken(tree);
    warnings.extend(
        model
            .inputs
            .iter()
            .filter(|i| own(i.span, &i.name) && !read.contains(&i.sym))
            .filter(|i| !rates.contains(i.name.as_str()))
            .map(|i| {
                Diagnostic::warning(code::UNUSED, format!("input `{}` is never used", i.name))
                    .primary(i.span, "declared here, read by no law")
                    .help("read it in a law, or make it an output to record it")
            }),
    );
    for st in &tree.statements {
        if let ast::Statement::Table(t) = st {
            if own(t.span, &t.name.name) && !tables.contains(&t.name.name) {
                warnings.push(
                    Diagnostic::warning(
                        code::UNUSED,
                        format!("table `{}` is never read", t.name.name),
                    )
                    .primary(t.name.span, "declared here, read by no `interp`")
                    .help(format!(
                        "read it with `interp({}, x)` in a law or an output, or remove it",
                        t.name.name
                    )),
                );
            }
        }
    }
    warnings
}

/// The first call in `e` that jumps: `sign` or `floor`. A `sign(x)` times factors that
/// vanish where `x` is zero (`sign(e)*sqrt(abs(e)/c)`, `x*sign(x)`) does not jump.
fn jumping(e: &Expr) -> Option<Func> {
    let mut found = None;
    match e {
        Expr::Call(f @ (Func::Sign | Func::Floor), _) => return Some(*f),
        Expr::Mul(_) => {
            let mut fs = Vec::new();
            factors(e, &mut fs);
            for (k, f) in fs.iter().enumerate() {
                let inner = match f {
                    Expr::Call(Func::Sign, x) if vanishes_with(&fs, k, &x[0]) => &x[0],
                    f => f,
                };
                found = found.or_else(|| jumping(inner));
            }
        }
        e => e.for_each_child(&mut |c| found = found.or_else(|| jumping(c))),
    }
    found
}

/// The factors of a product, nested products taken apart.
fn factors<'e>(e: &'e Expr, out: &mut Vec<&'e Expr>) {
    match e {
        Expr::Mul(fs) => fs.iter().for_each(|f| factors(f, out)),
        e => out.push(e),
    }
}

/// Whether the factors of `fs` other than the `k`th are zero where `x` is, `x` a symbol
/// or a symbol times numbers and reciprocals (`e/K`: zero where the symbol is, and only
/// there).
fn vanishes_with(fs: &[&Expr], k: usize, x: &Expr) -> bool {
    let never_zero = |f: &Expr| match f {
        Expr::Num(v) => *v != 0.0,
        Expr::Pow(_, n) => matches!(**n, Expr::Num(n) if n < 0.0),
        _ => false,
    };
    let s = match simplify(x) {
        Expr::Sym(s) => s,
        Expr::Mul(xs) => match xs.iter().partition::<Vec<_>, _>(|f| never_zero(f)) {
            (_, rest) if rest.len() == 1 => match rest[0] {
                Expr::Sym(s) => *s,
                _ => return false,
            },
            _ => return false,
        },
        _ => return false,
    };
    let others: Vec<Expr> = (0..fs.len())
        .filter(|&j| j != k)
        .map(|j| fs[j].clone())
        .collect();
    // Simplified first, so that `x/x` is 1 and not a zero over a zero.
    let others = simplify(&Expr::mul(others));
    simplify(&others.substitute(&|y| (y == s).then(Expr::zero))).is_zero()
}

/// Laws that jump without an event (`sign`, `floor` and what is written with it): the
/// solver steps across the jump without knowing where it is.
fn jumps(model: &Model, file: FileId) -> Vec<Diagnostic> {
    let g = &model.graph;
    let laws = g.nodes().filter_map(|n| g.node(n).law()).map(|law| {
        (
            &law.value,
            law.span,
            "jumps here, where the solver does not look for it",
        )
    });
    let rates = model.aux_states.iter().map(|s| {
        (
            &s.derivative,
            s.span,
            "its rate, `der(…) = …`, jumps where the solver does not look for it",
        )
    });
    let inputs = model.inputs.iter().map(|i| {
        (
            &i.value,
            i.span,
            "jumps where the solver does not look for it",
        )
    });
    laws.chain(rates)
        .chain(inputs)
        .filter(|(_, span, _)| span.file == file)
        .filter_map(|(e, span, label)| {
            let f = jumping(e)?;
            let (what, instead) = match f {
                Func::Sign => (
                    "`sign`",
                    "write it with `if`, whose comparison is an event: `if x > 0 then 1 else -1`",
                ),
                _ => (
                    "`floor` (or `ceil`, `integer`, `mod`, `rem`, `div`)",
                    "write the steps with `if` on a comparison, which is an event, or give `--max-step` below the width of a step",
                ),
            };
            Some(
                Diagnostic::warning(
                    code::JUMP,
                    format!("{what} jumps without an event: the solver steps across the jump"),
                )
                .primary(span, label)
                .help(instead),
            )
        })
        .collect()
}

/// Linear moduli whose value, from the parameters, makes the element unphysical, or
/// (a resistance of zero that must give its flow) makes the equations divide by zero.
fn moduli(
    model: &Model,
    causality: &Causality,
    file: FileId,
    overrides: &[(usize, f64)],
) -> Vec<Diagnostic> {
    let Ok(values) = model.constant_values(overrides) else {
        return Vec::new();
    };
    let g = &model.graph;
    let mut warnings = Vec::new();
    for n in g.nodes() {
        let node = g.node(n);
        let (Some(kind), Some(law)) = (node.element(), node.law()) else {
            continue;
        };
        // A component's element is the component's business (a lever arm of zero in a
        // body point is a choice): only the model's own are looked at.
        if law.form != LawForm::Modulus || node.span.file != file || node.instance.is_some() {
            continue;
        }
        let v = law.value.eval(&values);
        if !v.is_finite() {
            continue;
        }
        let problem = match kind {
            ElementKind::C | ElementKind::I if v <= 0.0 => Some((
                "a storage element's capacity or inertia must be positive: the state then grows without bound or the equations divide by zero",
                "check the sign and the units of the value",
            )),
            ElementKind::R if v < 0.0 => Some((
                "a negative resistance gives power to the model instead of dissipating it",
                "write the resistance positive; a source of power is an Se or an Sf",
            )),
            // Given a flow, `e = 0·f` is a short and harmless; given an effort, the flow
            // is `e/0`.
            ElementKind::R
                if v == 0.0
                    && g.ports(n).first().is_some_and(|p| causality.receives_effort(p)) =>
            {
                Some((
                "causality has this resistor give its flow from its effort, f = e/R: the equations divide by zero",
                "give it a resistance; a short circuit is a bond straight to the junction",
                ))
            }
            ElementKind::TF | ElementKind::GY if v == 0.0 => Some((
                "a modulus of zero cuts the transformer or gyrator: one side sees nothing of the other",
                "check the value; leave the element out if the sides are not coupled",
            )),
            _ => None,
        };
        if let Some((why, help)) = problem {
            warnings.push(
                Diagnostic::warning(
                    code::SUSPICIOUS_MODULUS,
                    format!(
                        "{} `{}` has modulus {}",
                        kind.name(),
                        node.name,
                        format_number(v)
                    ),
                )
                .primary(law.span, why)
                .help(help),
            );
        }
    }
    warnings
}

/// Adds a check for each table read (a table and its argument, once however often they
/// appear): the argument stays within the table's first and last points. Outside, the
/// table holds its end value, which is rarely what a model means.
pub fn add_table_checks(model: &mut Model) {
    use crate::symbolic::{CmpOp, Expr};
    let mut reads: Vec<(
        std::rc::Rc<crate::symbolic::Table>,
        Expr,
        crate::source::Span,
    )> = Vec::new();
    let mut look = |e: &Expr, span: crate::source::Span| {
        e.for_each_table(&mut |t, x| {
            // A table and its slopes (`der(interp(t, x))`) are one read.
            let read = |u: &crate::symbolic::Table| u.declared_name() == t.declared_name();
            if !reads.iter().any(|(u, y, _)| read(u) && y == x) {
                reads.push((t.clone(), x.clone(), span));
            }
        })
    };
    let g = &model.graph;
    for n in g.nodes() {
        if let Some(law) = g.node(n).law() {
            look(&law.value, law.span);
        }
    }
    for o in model.outputs.iter().chain(&model.inputs) {
        look(&o.value, o.span);
    }
    for s in &model.aux_states {
        look(&s.derivative, s.span);
    }
    for (table, x, span) in reads {
        let (Some(&lo), Some(&hi)) = (table.xs.first(), table.xs.last()) else {
            continue;
        };
        let condition = Expr::And(
            vec![
                Expr::cmp(CmpOp::Ge, x.clone(), Expr::Num(lo)),
                Expr::cmp(CmpOp::Le, x, Expr::Num(hi)),
            ]
            .into(),
        );
        model.table_checks.push(crate::model::Limit {
            condition,
            text: format!(
                "table `{}` read within {} … {}",
                table.declared_name(),
                format_number(lo),
                format_number(hi)
            ),
            message: None,
            span,
        });
    }
}

/// A table read outside its points during a run.
pub fn table_warning(check: &crate::model::Limit, failed: f64, worst: f64) -> Diagnostic {
    Diagnostic::warning(
        code::TABLE_RANGE,
        format!(
            "{} is not kept: from t = {} it is read up to {} beyond its points, where it holds its end value",
            check.text.replacen(" read within", " (points", 1) + ")",
            crate::report::format_value(failed),
            crate::report::format_value(-worst)
        ),
    )
    .primary(check.span, "the table is read here")
    .help("extend the table to cover the run, or keep the run within it (--stop, or a limit with `assert`)")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sign(x)` jumps unless what multiplies it vanishes with `x`: nested products count
    /// as one, and `x/x` is 1, not a zero.
    #[test]
    fn a_sign_times_what_vanishes_with_its_argument_does_not_jump() {
        let (x, c) = (Expr::Sym(Sym(0)), Expr::Sym(Sym(1)));
        let sign = || Expr::call(Func::Sign, vec![x.clone()]);
        let root = Expr::call(
            Func::Sqrt,
            vec![Expr::call(Func::Abs, vec![x.clone()]) / c.clone()],
        );
        assert_eq!(jumping(&(sign() * root.clone())), None);
        assert_eq!(jumping(&(x.clone() * sign())), None);
        assert_eq!(jumping(&(sign() * x.clone() / x.clone())), Some(Func::Sign));
        assert_eq!(jumping(&(Expr::Num(2.0) * sign())), Some(Func::Sign));
        assert_eq!(jumping(&(sign() * c.clone())), Some(Func::Sign));
        // A multiple of the symbol is zero where it is; what else can be zero is not.
        let scaled = Expr::call(Func::Sign, vec![x.clone() / c.clone()]);
        assert_eq!(jumping(&(scaled * root.clone())), None);
        let other = Expr::call(Func::Sign, vec![x.clone() * (x.clone() - c.clone())]);
        assert_eq!(jumping(&(other * root.clone())), Some(Func::Sign));
        let square = Expr::pow(x.clone(), Expr::Num(2.0));
        let other = Expr::call(Func::Sign, vec![square * c.clone()]);
        assert_eq!(jumping(&(other * c.clone())), Some(Func::Sign));
        // Its argument is still looked into, and so is what multiplies it.
        let floor = Expr::call(Func::Floor, vec![x.clone()]);
        assert_eq!(
            jumping(&(sign() * floor.clone() * x.clone())),
            Some(Func::Floor)
        );
        assert_eq!(jumping(&(sign() * root + floor)), Some(Func::Floor));
    }
}
