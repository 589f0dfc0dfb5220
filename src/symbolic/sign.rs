//! What can be said of an expression's sign from its form alone: enough to know that
//! `1 + m*sin(x)^2` never vanishes (m ≥ 0) while `r*sin(x)` does.

use super::expr::{Expr, Func, Sym};

/// An expression's sign, as far as its form shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    Positive,
    Negative,
    NonNegative,
    NonPositive,
    Unknown,
}

use Sign::*;

impl Sign {
    pub fn of_number(v: f64) -> Sign {
        if v > 0.0 {
            Positive
        } else if v < 0.0 {
            Negative
        } else if v == 0.0 {
            NonNegative
        } else {
            Unknown
        }
    }

    /// Never zero.
    pub fn nonzero(self) -> bool {
        matches!(self, Positive | Negative)
    }

    fn negate(self) -> Sign {
        match self {
            Positive => Negative,
            Negative => Positive,
            NonNegative => NonPositive,
            NonPositive => NonNegative,
            Unknown => Unknown,
        }
    }

    fn times(self, b: Sign) -> Sign {
        match (self, b) {
            (Unknown, _) | (_, Unknown) => Unknown,
            (Positive, s) | (s, Positive) => s,
            (Negative, s) | (s, Negative) => s.negate(),
            (NonNegative, NonNegative) | (NonPositive, NonPositive) => NonNegative,
            _ => NonPositive,
        }
    }

    fn plus(self, b: Sign) -> Sign {
        match (self, b) {
            (Positive, Positive | NonNegative) | (NonNegative, Positive) => Positive,
            (Negative, Negative | NonPositive) | (NonPositive, Negative) => Negative,
            (NonNegative, NonNegative) => NonNegative,
            (NonPositive, NonPositive) => NonPositive,
            _ => Unknown,
        }
    }
}

/// The sign of `e`, given the signs of its symbols.
pub fn sign(e: &Expr, of_sym: &dyn Fn(Sym) -> Sign) -> Sign {
    match e {
        Expr::Num(v) => Sign::of_number(*v),
        Expr::Sym(s) => of_sym(*s),
        Expr::Add(terms) => terms
            .iter()
            .map(|t| sign(t, of_sym))
            .reduce(Sign::plus)
            .unwrap_or(NonNegative),
        Expr::Mul(factors) => factors
            .iter()
            .map(|f| sign(f, of_sym))
            .fold(Positive, Sign::times),
        Expr::Pow(base, exponent) => {
            let b = sign(base, of_sym);
            match exponent.as_num() {
                _ if b == Positive => Positive,
                Some(n) if n.fract() == 0.0 && n % 2.0 == 0.0 => {
                    if b.nonzero() {
                        Positive
                    } else {
                        NonNegative
                    }
                }
                Some(n) if n.fract() == 0.0 => b,
                _ if b == NonNegative => NonNegative,
                _ => Unknown,
            }
        }
        Expr::Call(f, args) => {
            let a = || sign(&args[0], of_sym);
            match f {
                Func::Exp | Func::Cosh => Positive,
                Func::Sqrt if a() == Positive => Positive,
                Func::Sqrt => NonNegative,
                Func::Abs if a().nonzero() => Positive,
                Func::Abs => NonNegative,
                Func::Sinh | Func::Tanh | Func::Asinh | Func::Atan => a(),
                _ => Unknown,
            }
        }
        _ => Unknown,
    }
}

/// The first divisor in `e` (the base of a negative power) that depends on a symbol
/// for which `varies` holds and whose sign does not rule out zero.
pub fn vanishing_divisor(
    e: &Expr,
    varies: &dyn Fn(Sym) -> bool,
    of_sym: &dyn Fn(Sym) -> Sign,
) -> Option<Expr> {
    let mut found = None;
    e.for_each_node(&mut |node| {
        if found.is_some() {
            return;
        }
        if let Expr::Pow(base, exponent) = node {
            let negative = exponent.as_num().is_some_and(|n| n < 0.0);
            let mut moving = false;
            base.for_each_sym(&mut |s| moving |= varies(s));
            if negative && moving && !sign(base, of_sym).nonzero() {
                found = Some((**base).clone());
            }
        }
    });
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_form_shows_what_cannot_vanish() {
        // x: a state of any sign; m: a parameter of unknown sign.
        let (x, m) = (Expr::sym(Sym(0)), Expr::sym(Sym(1)));
        let of_sym = |_: Sym| Unknown;
        let sin2 = Expr::pow(Expr::call(Func::Sin, vec![x.clone()]), Expr::Num(2.0));
        let m2 = Expr::pow(m.clone(), Expr::Num(2.0));
        let cannot = Expr::add(vec![Expr::Num(1.0), Expr::mul(vec![m2, sin2.clone()])]);
        assert_eq!(sign(&cannot, &of_sym), Positive);
        let can = Expr::mul(vec![m.clone(), Expr::call(Func::Sin, vec![x.clone()])]);
        assert_eq!(sign(&can, &of_sym), Unknown);
        let varies = |s: Sym| s == Sym(0);
        let over = |d: &Expr| Expr::mul(vec![m.clone(), Expr::recip(d.clone())]);
        assert!(vanishing_divisor(&over(&cannot), &varies, &of_sym).is_none());
        assert!(vanishing_divisor(&over(&can), &varies, &of_sym).is_some());
        // Dividing by a parameter alone is not a varying divisor.
        assert!(vanishing_divisor(&over(&m), &varies, &of_sym).is_none());
    }
}
