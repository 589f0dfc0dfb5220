//! Syntax tree back to model text that parses to the same tree (spans aside): for a
//! session that saves what was added to a model, and for the property test that
//! printing and parsing agree. Every operation is parenthesised, so that the text needs
//! no precedence to read back; numbers are written so that they parse to the same double.

use super::ast::{BinOp, Expr, ExprKind, JunctionKind, Model, ParameterDecl, Statement};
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
    let unit = |d: &Option<super::ast::Doc>| {
        d.as_ref()
            .map_or(String::new(), |d| format!("(unit = \"{}\")", d.text))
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
            let one = |p: &ParameterDecl| {
                let unit = unit(&p.unit);
                match &p.value {
                    Some(v) => format!("{}{unit} = {}{}", p.name.name, expr_text(v), doc(&p.doc)),
                    None => format!("{}{unit}{}", p.name.name, doc(&p.doc)),
                }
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
            let units: Vec<String> = t
                .units
                .iter()
                .map(|(n, d)| format!("{} = \"{}\"", n.name, d.text))
                .collect();
            let units = if units.is_empty() {
                String::new()
            } else {
                format!("({})", units.join(", "))
            };
            format!("table {}{units} = [{}];", t.name.name, rows.join("; "))
        }
        Statement::Output(o) => format!(
            "output Real {}{} = {}{};",
            o.name.name,
            unit(&o.unit),
            expr_text(&o.value),
            doc(&o.doc)
        ),
        Statement::Input(o) => format!(
            "input Real {}{} = {}{};",
            o.name.name,
            unit(&o.unit),
            expr_text(&o.value),
            doc(&o.doc)
        ),
        Statement::State(s) => {
            let mut parts: Vec<String> = s
                .args
                .iter()
                .map(|a| format!("{} = {}", a.name.name, expr_text(&a.value)))
                .collect();
            parts.extend(s.unit.iter().map(|u| format!("unit = \"{}\"", u.text)));
            let a = if parts.is_empty() {
                String::new()
            } else {
                format!("({})", parts.join(", "))
            };
            format!("state Real {}{a}{};", s.name.name, doc(&s.doc))
        }
        Statement::Der(d) => format!("der({}) = {};", d.name.name, expr_text(&d.value)),
        Statement::StopWhen(s) => format!("stop when {};", expr_text(&s.condition)),
        Statement::Assert(a) => format!("assert {}{};", expr_text(&a.condition), doc(&a.message)),
        Statement::Ports(p) => {
            let direction = p
                .direction
                .as_ref()
                .map_or(String::new(), |d| format!("{} ", d.name));
            let domain = p
                .domain
                .as_ref()
                .map_or(String::new(), |d| format!(": {}", d.name));
            format!("port {direction}{}{domain};", names(&p.names))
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

/// An expression as a person writes it: parentheses only where precedence needs them
/// (`spring.q < 0.015`, `(a + b)*c`, `-x^2`).
pub fn readable(e: &Expr) -> String {
    readable_above(e, 0)
}

/// How tightly an operator binds: `or` loosest, `^` tightest.
fn precedence(op: BinOp) -> u8 {
    match op {
        BinOp::Or => 1,
        BinOp::And => 2,
        BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => 4,
        BinOp::Add | BinOp::Sub => 5,
        BinOp::Mul | BinOp::Div => 6,
        BinOp::Pow => 8,
    }
}

/// `e` in a place that needs at least `least` precedence, in parentheses if it binds
/// more loosely.
fn readable_above(e: &Expr, least: u8) -> String {
    let (text, own) = match &e.kind {
        ExprKind::Binary(op, a, b) => {
            let p = precedence(*op);
            // Left-associative but for `^`.
            let (left, right) = if *op == BinOp::Pow {
                (p + 1, p)
            } else {
                (p, p + 1)
            };
            let gap = if matches!(op, BinOp::Mul | BinOp::Div | BinOp::Pow) {
                ""
            } else {
                " "
            };
            let text = format!(
                "{}{gap}{}{gap}{}",
                readable_above(a, left),
                op.text(),
                readable_above(b, right)
            );
            (text, p)
        }
        ExprKind::Neg(x) => (format!("-{}", readable_above(x, 7)), 7),
        ExprKind::Not(x) => (format!("not {}", readable_above(x, 3)), 3),
        ExprKind::If(c, a, b) => (
            format!(
                "if {} then {} else {}",
                readable(c),
                readable(a),
                readable_above(b, 0)
            ),
            0,
        ),
        ExprKind::Call(f, args) => (
            format!(
                "{}({})",
                f.name,
                args.iter().map(readable).collect::<Vec<_>>().join(", ")
            ),
            9,
        ),
        // Numbers as people write them: 1000 and 0.015, 1e-9 and 3e12.
        ExprKind::Number(v) if *v == 0.0 || (1e-4..1e7).contains(&v.abs()) => (format!("{v}"), 9),
        _ => (expr_text(e), 9),
    };
    if own < least {
        format!("({text})")
    } else {
        text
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

#[cfg(test)]
mod tests {
    use super::readable;

    fn parse(text: &str) -> Option<crate::syntax::ast::Expr> {
        let mut sources = crate::source::Sources::new();
        let file = sources.add("e", text);
        crate::syntax::parse_expr(&sources, file).ok()
    }

    /// Parentheses where precedence needs them and nowhere else; the text parses back to
    /// the same tree.
    #[test]
    fn readable_expressions_keep_only_needed_parentheses() {
        for (text, wanted) in [
            ("spring.q < 0.015", "spring.q < 0.015"),
            ("m.f > -1", "m.f > -1"),
            ("(a + b)*c", "(a + b)*c"),
            ("a - (b - c)", "a - (b - c)"),
            ("(a - b) - c", "a - b - c"),
            ("-x^2", "-x^2"),
            ("(-x)^2", "(-x)^2"),
            ("a^b^c", "a^b^c"),
            ("(a^b)^c", "(a^b)^c"),
            ("a < 1 and (b > 2 or c > 3)", "a < 1 and (b > 2 or c > 3)"),
            ("not (a < 1)", "not a < 1"),
            ("abs(x - 1)/2", "abs(x - 1)/2"),
            ("q < 1000 or q > 1e-9", "q < 1000 or q > 1e-9"),
        ] {
            let e = parse(text).expect("parses");
            let shown = readable(&e);
            assert_eq!(shown, wanted, "{text}");
            let again = parse(&shown).expect("parses back");
            assert_eq!(super::expr_text(&again), super::expr_text(&e), "{text}");
        }
    }
}
