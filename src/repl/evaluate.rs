//! An expression typed at the prompt, evaluated with the values of names known now: the
//! parameters, and the last run's final row.

use crate::diagnostics::{closest, code, Diagnostic};
use crate::symbolic::Func;
use crate::syntax::ast::{dotted, path_span, BinOp, Expr, ExprKind};

pub fn evaluate(e: &Expr, names: &[(String, f64)]) -> Result<f64, Diagnostic> {
    let value = |x: &Expr| evaluate(x, names);
    let truth = |b: bool| if b { 1.0 } else { 0.0 };
    Ok(match &e.kind {
        ExprKind::Number(v) => *v,
        ExprKind::Name(path) => {
            let name = dotted(path);
            match names.iter().rev().find(|(n, _)| *n == name) {
                Some((_, v)) => *v,
                None => {
                    return Err(no_value(
                        &name,
                        path_span(path),
                        "not a parameter or a column of the last run",
                        names.iter().map(|(n, _)| n.as_str()),
                        "parameters are known, and after `:sim` the run's columns at its end",
                    ))
                }
            }
        }
        ExprKind::Neg(x) => -value(x)?,
        ExprKind::Not(x) => truth(value(x)? == 0.0),
        ExprKind::Binary(op, a, b) => {
            let (a, b) = (value(a)?, value(b)?);
            match op {
                BinOp::Add => a + b,
                BinOp::Sub => a - b,
                BinOp::Mul => a * b,
                BinOp::Div => a / b,
                BinOp::Pow => a.powf(b),
                BinOp::Lt => truth(a < b),
                BinOp::Le => truth(a <= b),
                BinOp::Gt => truth(a > b),
                BinOp::Ge => truth(a >= b),
                BinOp::Eq => truth(a == b),
                BinOp::Ne => truth(a != b),
                BinOp::And => truth(a != 0.0 && b != 0.0),
                BinOp::Or => truth(a != 0.0 || b != 0.0),
            }
        }
        ExprKind::If(c, a, b) => {
            if value(c)? != 0.0 {
                value(a)?
            } else {
                value(b)?
            }
        }
        // A state's rate at the last run's end, `der(mass.p)`.
        ExprKind::Call(f, args) if f.name == "der" => {
            let [Expr {
                kind: ExprKind::Name(path),
                span,
            }] = &args[..]
            else {
                return Err(Diagnostic::error(code::BAD_CALL, "`der` takes one state's name")
                    .primary(f.span, "not a state's name")
                    .help("write `der(mass.p)` for the rate of the state `mass.p` at the last run's end"));
            };
            let name = format!("der({})", dotted(path));
            match names.iter().rev().find(|(n, _)| *n == name) {
                Some((_, v)) if v.is_nan() => {
                    return Err(Diagnostic::error(
                        code::UNKNOWN_NAME,
                        format!(
                        "`{name}` has no value: the model's algebraic unknowns do not settle at the run's end"
                    ),
                    )
                    .primary(*span, "a state of a DAE")
                    .help("declare an output of what you want to see, and `:sim` again"))
                }
                Some((_, v)) => *v,
                None => {
                    let rates = names.iter().filter(|(n, _)| n.starts_with("der("));
                    return Err(no_value(
                        &name,
                        *span,
                        "not a state of the last run",
                        rates.map(|(n, _)| n.as_str()),
                        "after `:sim`, `der(x)` is the rate of the state x at the run's end",
                    ));
                }
            }
        }
        ExprKind::Call(f, args) => {
            let values = args.iter().map(value).collect::<Result<Vec<_>, _>>()?;
            let func = Func::from_name(&f.name).filter(|g| g.arity() == args.len());
            let result = match func {
                Some(func) => Some(func.apply(&values)),
                // `mod`, `hypot`, …: as a law has them.
                None => crate::elaborate::derived_value(&f.name, &values),
            };
            let Some(result) = result else {
                return Err(Diagnostic::error(
                    code::BAD_CALL,
                    format!("`{}` of {} arguments cannot be evaluated here", f.name, args.len()),
                )
                .primary(f.span, "not a function of that many arguments")
                .help("the functions are those of the language (sin, exp, sqrt, atan2, min, …); tables are read in a model, not at the prompt"));
            };
            result
        }
        ExprKind::BondVar(n, v) => {
            return Err(Diagnostic::error(
                code::UNKNOWN_NAME,
                format!("`bond[{n}].{}` has no value here", v.name),
            )
            .primary(e.span, "bond variables are not kept by a run")
            .help("the run keeps the states and outputs: `:show` lists them"))
        }
    })
}

/// `name` has no value at the prompt: the closest of `known`, or `otherwise`.
fn no_value<'a>(
    name: &str,
    span: crate::source::Span,
    label: &str,
    known: impl Iterator<Item = &'a str>,
    otherwise: &str,
) -> Diagnostic {
    let hint = match closest(name, known) {
        Some(c) => format!("did you mean `{c}`?"),
        None => otherwise.to_string(),
    };
    Diagnostic::error(code::UNKNOWN_NAME, format!("`{name}` has no value here"))
        .primary(span, label)
        .help(hint)
}
