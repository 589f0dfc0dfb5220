//! Infix printing that Octave and sympy both read: `^` for powers, calls by name,
//! numbers in shortest round-trip form.

use super::expr::{Expr, Sym};

/// A number in the shortest form that reads back to the same f64.
pub fn format_number(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    let exponent = v.abs().log10().floor();
    if (-4.0..16.0).contains(&exponent) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Prints expressions, naming symbols through a closure.
pub struct Printer<'a> {
    name: &'a dyn Fn(Sym) -> String,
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
        Printer { name }
    }

    pub fn print(&self, e: &Expr) -> String {
        self.go(e).0
    }

    /// The text and how strongly it binds.
    fn go(&self, e: &Expr) -> (String, u8) {
        match e {
            Expr::Num(v) if *v < 0.0 => (format_number(*v), UNARY),
            Expr::Num(v) => (format_number(*v), ATOM),
            Expr::Sym(s) => ((self.name)(*s), ATOM),
            Expr::Call(f, args) => {
                let args: Vec<String> = args.iter().map(|a| self.print(a)).collect();
                (format!("{}({})", f.name(), args.join(", ")), ATOM)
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
            Expr::If(c, a, b) => (
                format!(
                    "if {} then {} else {}",
                    self.wrapped(c, OR),
                    self.wrapped(a, OR),
                    self.wrapped(b, IF)
                ),
                IF,
            ),
            Expr::Table(t, x) => (format!("interp({}, {})", t.name, self.print(x)), ATOM),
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

    fn joined(&self, xs: &[Expr], separator: &str, at_least: u8) -> String {
        xs.iter()
            .map(|x| self.wrapped(x, at_least))
            .collect::<Vec<_>>()
            .join(separator)
    }

    fn wrapped(&self, e: &Expr, at_least: u8) -> String {
        let (s, strength) = self.go(e);
        if strength < at_least {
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
        if coefficient != 1.0 || rest.is_empty() {
            numerator.push(format_number(coefficient));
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
}
