//! Syntax tree back to model text that parses to the same tree (spans aside): for a
//! session that saves what was added to a model, and for the property test that
//! printing and parsing agree. Every operation is parenthesised, so that the text needs
//! no precedence to read back; numbers are written so that they parse to the same double.

use super::ast::{Expr, ExprKind, JunctionKind, Model, ParameterDecl, Statement};
use std::fmt::Write;

/// A model (or, with `keyword` "component", a component) as text.
pub fn model_text(model: &Model, keyword: &str) -> String {
    let mut out = String::new();
    let _ = write!(out, "{keyword} {}", model.name.name);
    if let Some(doc) = &model.doc {
        let _ = write!(out, " \"{}\"", doc.text);
    }
    out.push('\n');
    for st in &model.statements {
        if let Some(line) = statement_text(st) {
            let _ = writeln!(out, "  {line}");
        }
    }
    let _ = writeln!(out, "end {};", model.name.name);
    out
}

/// One statement on a line; `None` for what the parser left out (its error reported).
pub fn statement_text(st: &Statement) -> Option<String> {
    let doc = |d: &Option<super::ast::Doc>| {
        d.as_ref()
            .map_or(String::new(), |d| format!(" \"{}\"", d.text))
    };
    let args = |args: &[super::ast::Argument]| {
        args.iter()
            .map(|a| format!("{} = {}", a.name.name, expr_text(&a.value)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let names = |names: &[super::ast::Ident]| {
        names
            .iter()
            .map(|n| n.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    Some(match st {
        Statement::Parameters(ps) => {
            let one = |p: &ParameterDecl| match &p.value {
                Some(v) => format!("{} = {}{}", p.name.name, expr_text(v), doc(&p.doc)),
                None => format!("{}{}", p.name.name, doc(&p.doc)),
            };
            let list: Vec<String> = ps.iter().map(one).collect();
            format!("parameter Real {};", list.join(", "))
        }
        Statement::Element(e) => format!(
            "{} {}({}){};",
            super::ast::dotted(&e.type_name),
            e.name.name,
            args(&e.args),
            doc(&e.doc)
        ),
        Statement::Junctions(j) => {
            let kind = match j.kind {
                JunctionKind::Zero => "0",
                JunctionKind::One => "1",
            };
            format!("{kind} {};", names(&j.names))
        }
        Statement::Bond(b) => {
            let number = b.number.map_or(String::new(), |(n, _)| format!("{n}: "));
            format!(
                "bond {number}{} -> {};",
                super::ast::dotted(&b.from),
                super::ast::dotted(&b.to)
            )
        }
        Statement::Experiment(x) => format!("experiment({});", args(&x.args)),
        Statement::Table(t) => {
            let rows: Vec<String> = t
                .rows
                .iter()
                .map(|r| r.iter().map(expr_text).collect::<Vec<_>>().join(", "))
                .collect();
            format!("table {} = [{}];", t.name.name, rows.join("; "))
        }
        Statement::Output(o) => format!(
            "output Real {} = {}{};",
            o.name.name,
            expr_text(&o.value),
            doc(&o.doc)
        ),
        Statement::Input(o) => format!(
            "input Real {} = {}{};",
            o.name.name,
            expr_text(&o.value),
            doc(&o.doc)
        ),
        Statement::State(s) => {
            let a = if s.args.is_empty() {
                String::new()
            } else {
                format!("({})", args(&s.args))
            };
            format!("state Real {}{a}{};", s.name.name, doc(&s.doc))
        }
        Statement::Der(d) => format!("der({}) = {};", d.name.name, expr_text(&d.value)),
        Statement::StopWhen(s) => format!("stop when {};", expr_text(&s.condition)),
        Statement::Ports(p) => {
            let direction = p
                .direction
                .as_ref()
                .map_or(String::new(), |d| format!("{} ", d.name));
            format!("port {direction}{};", names(&p.names))
        }
        Statement::Import(i) => format!(
            "import {}{};",
            super::ast::dotted(&i.path),
            if i.all { ".*" } else { "" }
        ),
        Statement::Placeholder(_) | Statement::Invalid(_) => return None,
    })
}

/// An expression, each operation in parentheses.
pub fn expr_text(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Number(v) => number_text(*v),
        ExprKind::Name(path) => super::ast::dotted(path),
        ExprKind::Neg(x) => format!("(-{})", expr_text(x)),
        ExprKind::Not(x) => format!("(not {})", expr_text(x)),
        ExprKind::Binary(op, a, b) => {
            format!("({} {} {})", expr_text(a), op.text(), expr_text(b))
        }
        ExprKind::Call(f, args) => format!(
            "{}({})",
            f.name,
            args.iter().map(expr_text).collect::<Vec<_>>().join(", ")
        ),
        ExprKind::If(c, a, b) => format!(
            "(if {} then {} else {})",
            expr_text(c),
            expr_text(a),
            expr_text(b)
        ),
        ExprKind::BondVar(n, v) => format!("bond[{n}].{}", v.name),
    }
}

/// A number that reads back as the same double: the shortest decimal, in exponent form
/// where that is shorter.
fn number_text(v: f64) -> String {
    let plain = format!("{v}");
    let exponent = format!("{v:e}");
    if exponent.len() < plain.len() {
        exponent
    } else {
        plain
    }
}
