//! Infix printing that Octave and sympy both read: `^` for powers, calls by name,
//! numbers in shortest round-trip form.

use super::expr::{CmpOp, Expr, Func, Sym};
use super::table::{Interpolation, Table};
use super::tidy::tidy;
use std::fmt::Write;

/// A number in a short form that reads back to the same f64: `3e12`, not
/// `3000000000000`; `0.005`, not `5e-3`.
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    // A constant folded from others carries their rounding (0.0019619999999999998 for
    // 1000*9.81/5e6): 15 significant digits give it back to within two units in the
    // last place, and read as what was meant.
    let rounded: f64 = format!("{v:.14e}").parse().unwrap_or(v);
    let v = if (rounded - v).abs() <= 2.0 * f64::EPSILON * v.abs() {
        rounded
    } else {
        v
    };
    let plain = format!("{v}");
    let exponent = format!("{v:e}");
    // The exponent form only where it saves reading a run of zeros.
    if exponent.len() + 3 < plain.len() {
        exponent
    } else {
        plain
    }
}

/// `v` as a fraction `p/q` with a small denominator, when that is what it is (to a few
/// units in the last place: `1/3`, or the 0.33333333333333337 that `1/(1 + 2)` rounds
/// to) and the fraction is shorter than the decimal.
fn as_fraction(v: f64) -> Option<(i64, i64)> {
    if v.fract() == 0.0 || !v.is_finite() {
        return None;
    }
    for q in 2..=24i64 {
        let p = (v * q as f64).round();
        if p.abs() < 1e6 && (p / q as f64 - v).abs() <= 4.0 * f64::EPSILON * v.abs() {
            let text = format!("{p}/{q}");
            return (text.len() < format_number(v).len()).then_some((p as i64, q));
        }
    }
    None
}

/// Whose syntax a printer writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Dialect {
    /// bgl's own, which is Modelica's but for tables (`interp(table, x)`).
    Bgl,
    Sympy,
    Matlab,
    Modelica,
}

/// Prints expressions, naming symbols through a closure.
pub struct Printer<'a> {
    name: &'a dyn Fn(Sym) -> String,
    dialect: Dialect,
    /// Print [`tidy`]'s form: fractions over common denominators.
    tidy: bool,
}

// Binding strength of what an expression prints as.
const IF: u8 = 1;
const OR: u8 = 2;
const AND: u8 = 3;
const NOT: u8 = 4;
const CMP: u8 = 5;
const SUM: u8 = 6;
const PRODUCT: u8 = 7;
const UNARY: u8 = 8;
const POWER: u8 = 9;
const ATOM: u8 = 10;

impl<'a> Printer<'a> {
    pub fn new(name: &'a dyn Fn(Sym) -> String) -> Printer<'a> {
        Printer {
            name,
            dialect: Dialect::Bgl,
            tidy: false,
        }
    }

    /// Prints what [`tidy`] makes of each expression: for people to read and check.
    pub fn tidied(self) -> Printer<'a> {
        Printer { tidy: true, ..self }
    }

    /// Text that `sympy.sympify` reads as the same function: `**`, `Abs`, `Min`, `Max`,
    /// `log(x, 10)`, `Piecewise`, `And`, relations as `Lt(a, b)`, and a table as the
    /// undefined function `interp_<table>(x)`.
    pub fn sympy(name: &'a dyn Fn(Sym) -> String) -> Printer<'a> {
        Printer {
            name,
            dialect: Dialect::Sympy,
            tidy: false,
        }
    }

    /// MATLAB and Octave: `~=`, `&&`, `||`, `~(…)`, `if` as `bgl_if(c, a, b)` and a table
    /// as `bgl_table(xs, ys, steps, x)` (functions the export writes beside).
    pub fn matlab(name: &'a dyn Fn(Sym) -> String) -> Printer<'a> {
        Printer {
            name,
            dialect: Dialect::Matlab,
            tidy: false,
        }
    }

    /// Modelica: bgl's syntax, with a table written out as an `if` chain over its
    /// segments and the inverse hyperbolic functions, which Modelica lacks, as logarithms.
    pub fn modelica(name: &'a dyn Fn(Sym) -> String) -> Printer<'a> {
        Printer {
            name,
            dialect: Dialect::Modelica,
            tidy: false,
        }
    }

    pub fn print(&self, e: &Expr) -> String {
        let plain = self.text(e);
        if !self.tidy {
            return plain;
        }
        // The tidied form where it reads shorter.
        let tidied = self.text(&tidy(e));
        if tidied.len() < plain.len() {
            tidied
        } else {
            plain
        }
    }

    fn text(&self, e: &Expr) -> String {
        self.go(e).0
    }

    /// The text and how strongly it binds.
    fn go(&self, e: &Expr) -> (String, u8) {
        match e {
            Expr::Pow(..)
            | Expr::Cmp(..)
            | Expr::And(_)
            | Expr::Or(_)
            | Expr::Not(_)
            | Expr::If(..)
            | Expr::Table(..)
                if self.dialect == Dialect::Sympy =>
            {
                self.sympy_only(e)
            }
            Expr::Cmp(..)
            | Expr::And(_)
            | Expr::Or(_)
            | Expr::Not(_)
            | Expr::If(..)
            | Expr::Table(..)
                if self.dialect == Dialect::Matlab =>
            {
                self.matlab_only(e)
            }
            Expr::Table(..) | Expr::Call(Func::Asinh | Func::Acosh | Func::Atanh, _)
                if self.dialect == Dialect::Modelica =>
            {
                self.modelica_only(e)
            }
            _ => self.plain(e),
        }
    }

    fn plain(&self, e: &Expr) -> (String, u8) {
        match e {
            // A lone constant that is a simple fraction reads as one: `2/3`, not
            // `0.6666666666666666` (a quotient, so it binds as a product does).
            Expr::Num(v) => match as_fraction(*v) {
                Some((p, q)) if p < 0 => (format!("{p}/{q}"), SUM),
                Some((p, q)) => (format!("{p}/{q}"), PRODUCT),
                None if *v < 0.0 => (format_number(*v), UNARY),
                None => (format_number(*v), ATOM),
            },
            Expr::Sym(s) => ((self.name)(*s), ATOM),
            Expr::Call(f, args) => {
                let args: Vec<String> = args.iter().map(|a| self.text(a)).collect();
                let name = match (self.dialect == Dialect::Sympy, f.name()) {
                    (true, "log10") => return (format!("log({}, 10)", args[0]), ATOM),
                    (true, "abs") => "Abs",
                    (true, "min") => "Min",
                    (true, "max") => "Max",
                    (_, name) => name,
                };
                (format!("{name}({})", args.join(", ")), ATOM)
            }
            // A lone reciprocal reads as a quotient: `1/C2`, not `C2^(-1)`.
            Expr::Pow(_, x) if matches!(**x, Expr::Num(v) if v < 0.0) => {
                self.product(std::slice::from_ref(e))
            }
            Expr::Pow(b, x) => {
                let base = self.wrapped(b, ATOM);
                let exp = self.wrapped(x, ATOM);
                (format!("{base}^{exp}"), POWER)
            }
            Expr::Mul(fs) => self.product(fs),
            Expr::Cmp(op, a, b) => (
                format!(
                    "{} {} {}",
                    self.wrapped(a, SUM),
                    op.text(),
                    self.wrapped(b, SUM)
                ),
                CMP,
            ),
            Expr::And(xs) => (self.joined(xs, " and ", NOT), AND),
            Expr::Or(xs) => (self.joined(xs, " or ", AND), OR),
            Expr::Not(x) => (format!("not {}", self.wrapped(x, CMP)), NOT),
            Expr::If(..) => {
                // An `else if` chain is written in one pass: formatting each branch
                // around the text of the rest would copy the rest once per level.
                let mut out = String::new();
                let mut e = e;
                while let Expr::If(c, a, b) = e {
                    let _ = write!(
                        out,
                        "if {} then {} else ",
                        self.wrapped(c, OR),
                        self.wrapped(a, OR)
                    );
                    e = b;
                }
                out.push_str(&self.wrapped(e, IF));
                (out, IF)
            }
            Expr::Table(t, x) => (format!("interp({}, {})", t.name, self.text(x)), ATOM),
            Expr::Add(ts) => {
                // Positive terms first, then those subtracted: `x/y - 2*z`.
                let (plus, minus): (Vec<&Expr>, Vec<&Expr>) =
                    ts.iter().partition(|t| negated(t).is_none());
                let mut out = String::new();
                for (i, t) in plus.into_iter().chain(minus).enumerate() {
                    match (i, negated(t)) {
                        (0, _) => out.push_str(&self.wrapped(t, SUM)),
                        (_, Some(pos)) => {
                            out.push_str(" - ");
                            out.push_str(&self.wrapped(&pos, PRODUCT));
                        }
                        (_, None) => {
                            out.push_str(" + ");
                            out.push_str(&self.wrapped(t, SUM));
                        }
                    }
                }
                (out, SUM)
            }
        }
    }

    /// What sympy writes as calls: powers, relations, logic, `if` and tables.
    fn sympy_only(&self, e: &Expr) -> (String, u8) {
        let call = |name: &str, xs: &[&Expr]| {
            let args: Vec<String> = xs.iter().map(|x| self.text(x)).collect();
            (format!("{name}({})", args.join(", ")), ATOM)
        };
        match e {
            Expr::Pow(_, x) if matches!(**x, Expr::Num(v) if v < 0.0) => {
                self.product(std::slice::from_ref(e))
            }
            Expr::Pow(b, x) => (
                format!("{}**{}", self.wrapped(b, ATOM), self.wrapped(x, ATOM)),
                POWER,
            ),
            Expr::Cmp(op, a, b) => {
                let name = match op {
                    CmpOp::Lt => "Lt",
                    CmpOp::Le => "Le",
                    CmpOp::Gt => "Gt",
                    CmpOp::Ge => "Ge",
                    CmpOp::Eq => "Eq",
                    CmpOp::Ne => "Ne",
                };
                call(name, &[a, b])
            }
            Expr::And(xs) => call("And", &xs.iter().collect::<Vec<_>>()),
            Expr::Or(xs) => call("Or", &xs.iter().collect::<Vec<_>>()),
            Expr::Not(x) => call("Not", &[x]),
            Expr::If(..) => {
                // One Piecewise for a whole `else if` chain, in one pass.
                let mut out = String::from("Piecewise(");
                let mut e = e;
                while let Expr::If(c, a, b) = e {
                    let _ = write!(out, "({}, {}), ", self.text(a), self.text(c));
                    e = b;
                }
                let _ = write!(out, "({}, True))", self.text(e));
                (out, ATOM)
            }
            Expr::Table(t, x) => call(&format!("interp_{}", sympy_id(&t.name)), &[x]),
            _ => self.plain(e),
        }
    }

    /// What MATLAB writes otherwise: relations, logic, `if` and tables.
    fn matlab_only(&self, e: &Expr) -> (String, u8) {
        match e {
            Expr::Cmp(op, a, b) => {
                let op = if *op == CmpOp::Ne { "~=" } else { op.text() };
                let (a, b) = (self.wrapped(a, SUM), self.wrapped(b, SUM));
                (format!("{a} {op} {b}"), CMP)
            }
            Expr::And(xs) => (self.joined(xs, " && ", CMP), AND),
            Expr::Or(xs) => (self.joined(xs, " || ", AND), OR),
            Expr::Not(x) => (format!("~({})", self.text(x)), UNARY),
            Expr::If(c, a, b) => {
                let args = [c, a, b].map(|x| self.text(x));
                (format!("bgl_if({})", args.join(", ")), ATOM)
            }
            Expr::Table(t, x) => {
                let list = |v: &[f64]| {
                    v.iter()
                        .map(|v| format!("{v:?}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                };
                let steps = (t.interpolation == Interpolation::Steps) as u8;
                let text = format!(
                    "bgl_table([{}], [{}], {steps}, {})",
                    list(&t.xs),
                    list(&t.ys),
                    self.text(x)
                );
                (text, ATOM)
            }
            _ => self.plain(e),
        }
    }

    /// What Modelica writes otherwise: tables and the inverse hyperbolic functions.
    fn modelica_only(&self, e: &Expr) -> (String, u8) {
        match e {
            Expr::Call(f, args) => {
                let x = self.wrapped(&args[0], POWER);
                let text = match f {
                    Func::Asinh => format!("log({x} + sqrt({x}^2 + 1))"),
                    Func::Acosh => format!("log({x} + sqrt({x}^2 - 1))"),
                    _ => format!("0.5*log((1 + {x})/(1 - {x}))"),
                };
                (text, if *f == Func::Atanh { PRODUCT } else { ATOM })
            }
            Expr::Table(t, x) => (table_chain(t, &self.wrapped(x, SUM)), IF),
            _ => self.plain(e),
        }
    }

    fn joined(&self, xs: &[Expr], separator: &str, at_least: u8) -> String {
        xs.iter()
            .map(|x| self.wrapped(x, at_least))
            .collect::<Vec<_>>()
            .join(separator)
    }

    fn wrapped(&self, e: &Expr, at_least: u8) -> String {
        let (s, strength) = self.go(e);
        // Modelica allows a sign only in front of a whole sum: `2*(-x)`, not `2*-x`.
        let signed_operand =
            self.dialect == Dialect::Modelica && strength == UNARY && at_least > SUM;
        if strength < at_least || signed_operand {
            format!("({s})")
        } else {
            s
        }
    }

    fn product(&self, fs: &[Expr]) -> (String, u8) {
        let (sign, coefficient, rest) = match fs.first() {
            Some(Expr::Num(c)) if *c < 0.0 => ("-", -c, &fs[1..]),
            Some(Expr::Num(c)) => ("", *c, &fs[1..]),
            _ => ("", 1.0, fs),
        };
        let mut numerator = Vec::new();
        let mut denominator = Vec::new();
        match as_fraction(coefficient) {
            Some((p, q)) => {
                if p != 1 || rest.is_empty() {
                    numerator.push(p.to_string());
                }
                denominator.push(q.to_string());
            }
            None if coefficient != 1.0 || rest.is_empty() => {
                numerator.push(format_number(coefficient))
            }
            None => {}
        }
        for f in rest {
            match f {
                Expr::Pow(b, x) if matches!(**x, Expr::Num(v) if v < 0.0) => {
                    let v = x.as_num().unwrap_or(-1.0);
                    let positive = if v == -1.0 {
                        (**b).clone()
                    } else {
                        Expr::pow((**b).clone(), Expr::Num(-v))
                    };
                    denominator.push(self.wrapped(&positive, POWER));
                }
                _ => numerator.push(self.wrapped(f, PRODUCT)),
            }
        }
        if numerator.is_empty() {
            numerator.push("1".to_string());
        }
        let mut out = format!("{sign}{}", numerator.join("*"));
        for d in denominator {
            out.push('/');
            out.push_str(&d);
        }
        (out, if sign.is_empty() { PRODUCT } else { UNARY })
    }
}

/// A table at `x` as an `if` chain over its segments, with the values of
/// [`Table::at`]: the end values outside (zero for the slopes of a table), a jump's value
/// the one after it.
fn table_chain(t: &Table, x: &str) -> String {
    let n = t.xs.len();
    let num = |v: f64| {
        let s = format_number(v);
        if v < 0.0 {
            format!("({s})")
        } else {
            s
        }
    };
    let steps = t.interpolation == Interpolation::Steps;
    let mut out = if steps {
        format!("if {x} < {} then 0", num(t.xs[0]))
    } else {
        format!("if {x} <= {} then {}", num(t.xs[0]), num(t.ys[0]))
    };
    for i in 0..n - 1 {
        let (x0, x1, y0, y1) = (t.xs[i], t.xs[i + 1], t.ys[i], t.ys[i + 1]);
        if x1 <= x0 {
            continue;
        }
        let value = if steps || y1 == y0 {
            num(y0)
        } else {
            let slope = (y1 - y0) / (x1 - x0);
            let from = if x0 == 0.0 {
                x.to_string()
            } else {
                format!("({x} - {})", num(x0))
            };
            format!("{} + {from}*{}", num(y0), num(slope))
        };
        let _ = write!(out, " elseif {x} < {} then {value}", num(x1));
    }
    let last = if steps { 0.0 } else { t.ys[n - 1] };
    let _ = write!(out, " else {}", num(last));
    out
}

/// A name as a Python identifier that sympy's own names cannot shadow: `cone.p` is
/// `cone_p_`, `E` is `E_`; `pi` stays, as it means π in both.
pub fn sympy_id(name: &str) -> String {
    if name == "pi" {
        return name.to_string();
    }
    let mut id: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if id.starts_with(|c: char| c.is_ascii_digit()) {
        id.insert(0, '_');
    }
    id.push('_');
    id
}

/// `-x` as `x`, when `e` prints with a leading minus.
fn negated(e: &Expr) -> Option<Expr> {
    match e {
        Expr::Num(v) if *v < 0.0 => Some(Expr::Num(-v)),
        Expr::Mul(fs) => match fs.first() {
            Some(Expr::Num(c)) if *c < 0.0 => {
                let mut fs = fs.to_vec();
                if *c == -1.0 {
                    fs.remove(0);
                } else {
                    fs[0] = Expr::Num(-c);
                }
                Some(if fs.len() == 1 {
                    fs.remove(0)
                } else {
                    Expr::mul(fs)
                })
            }
            _ => None,
        },
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{simplify, Func};

    fn show(e: &Expr) -> String {
        let names = |s: Sym| ["x", "y", "z"][s.0 as usize].to_string();
        Printer::new(&names).print(e)
    }

    fn s(i: u32) -> Expr {
        Expr::Sym(Sym(i))
    }

    #[test]
    fn prints_minimal_parentheses() {
        let e = simplify(&(s(0) / s(1) - s(2) * Expr::Num(2.0)));
        assert_eq!(show(&e), "x/y - 2*z");
        let p = Expr::pow(s(0) + s(1), Expr::Num(-2.0));
        assert_eq!(show(&(s(2) * p)), "z/(x + y)^2");
        let n = Expr::pow(s(0), Expr::Num(-0.5));
        assert_eq!(show(&n), "1/x^0.5");
        let c = Expr::call(Func::Atan2, vec![s(0), -s(1)]);
        assert_eq!(show(&c), "atan2(x, -y)");
    }

    #[test]
    fn numbers_read_back_exactly() {
        for v in [0.1, 1e-8, 2.5e20, 123456.789, -3.0, 1.0 / 3.0] {
            assert_eq!(format_number(v).parse::<f64>().ok(), Some(v));
        }
        assert_eq!(format_number(1e-8), "1e-8");
        assert_eq!(format_number(0.01), "0.01");
    }

    /// An `else if` chain prints in one pass (100,000 levels took 22 s when each level
    /// copied the text of the rest), and is one Piecewise for sympy.
    #[test]
    fn else_if_chains_print_flat() {
        let gt = |i: u32| Expr::cmp(CmpOp::Gt, s(i), Expr::zero());
        let chain = Expr::if_then_else(
            gt(0),
            Expr::Num(1.0),
            Expr::if_then_else(gt(1), Expr::Num(2.0), Expr::Num(3.0)),
        );
        assert_eq!(show(&chain), "if x > 0 then 1 else if y > 0 then 2 else 3");
        let names = |s: Sym| ["x", "y", "z"][s.0 as usize].to_string();
        assert_eq!(
            Printer::sympy(&names).print(&chain),
            "Piecewise((1, Gt(x, 0)), (2, Gt(y, 0)), (3, True))"
        );
    }

    /// Modelica takes a sign only before a whole sum, and has no inverse hyperbolic
    /// functions; MATLAB writes logic with its own operators.
    #[test]
    fn dialects_write_what_their_tools_read() {
        let names = |s: Sym| ["x", "y", "z"][s.0 as usize].to_string();
        let product = Expr::mul(vec![Expr::Num(2.0), -s(0), s(1)]);
        assert_eq!(Printer::modelica(&names).print(&product), "2*(-x)*y");
        let asinh = Expr::call(Func::Asinh, vec![s(0)]);
        assert_eq!(
            Printer::modelica(&names).print(&asinh),
            "log(x + sqrt(x^2 + 1))"
        );
        let gt = Expr::cmp(CmpOp::Ne, s(0), Expr::zero());
        let logic = Expr::if_then_else(Expr::negation(gt), s(1), s(2));
        assert_eq!(
            Printer::matlab(&names).print(&logic),
            "bgl_if(~(x ~= 0), y, z)"
        );
    }

    #[test]
    fn lone_fractions_read_as_fractions() {
        assert_eq!(show(&Expr::Num(2.0 / 3.0)), "2/3");
        assert_eq!(show(&Expr::Num(0.1)), "0.1");
        assert_eq!(show(&(Expr::Num(4.0 / 3.0) + s(0))), "4/3 + x");
        let power = Expr::pow(Expr::Num(2.0 / 3.0), s(0));
        assert_eq!(show(&power), "(2/3)^x");
        let negative = Expr::pow(Expr::Num(-2.0 / 3.0), s(0));
        assert_eq!(show(&negative), "(-2/3)^x");
    }
}
