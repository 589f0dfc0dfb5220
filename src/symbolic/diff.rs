//! Symbolic differentiation. The result is simplified.

use super::expr::{Expr, Func, Sym};
use super::simplify::{simplify, simplify_substituted};
use super::table::Interpolation;
use std::rc::Rc;

/// d e / d s, simplified.
pub fn diff(e: &Expr, s: Sym) -> Expr {
    match coefficient_of(e, s) {
        Some(c) => c,
        None => simplify(&d(e, s)),
    }
}

/// The factor `c` when `s` appears in `e` only in one term, as a factor `s` of it whose
/// other factors are free of `s` (a Jacobian's rows are mostly sums of such terms, `k·q`
/// or `b·v/m`): what differentiating and simplifying would give, exactly, found without
/// either.
fn coefficient_of(e: &Expr, s: Sym) -> Option<Expr> {
    let terms = match e {
        Expr::Add(ts) => &ts[..],
        one => std::slice::from_ref(one),
    };
    let mut found = None;
    for t in terms {
        let c = match t {
            Expr::Sym(x) if *x == s => Expr::one(),
            Expr::Mul(fs) => {
                let at = fs.iter().position(|f| matches!(f, Expr::Sym(x) if *x == s));
                let others = |i: usize| fs.iter().enumerate().filter(move |&(j, _)| j != i);
                match at {
                    Some(i) if !others(i).any(|(_, f)| f.depends_on(s)) => {
                        let rest: Vec<Expr> = others(i).map(|(_, f)| f.clone()).collect();
                        match <[Expr; 1]>::try_from(rest) {
                            Ok([one]) => one,
                            Err(rest) => Expr::mul(rest),
                        }
                    }
                    _ if t.depends_on(s) => return None,
                    _ => continue,
                }
            }
            t if t.depends_on(s) => return None,
            _ => continue,
        };
        if found.replace(c).is_some() {
            return None;
        }
    }
    found
}

/// `e` as `a·s + c` when it is linear in `s` (`a` and `c` free of `s`, `a` not zero).
pub fn solve_linear(e: &Expr, s: Sym) -> Option<(Expr, Expr)> {
    let a = diff(e, s);
    if a.is_zero() || a.depends_on(s) {
        return None;
    }
    let c = simplify_substituted(e, &|t| (t == s).then(Expr::zero));
    Some((a, c))
}

/// Heaviside step, (1 + sign x)/2: the derivative weight of `min` and `max`.
fn step(x: Expr) -> Expr {
    Expr::Num(0.5) * (Expr::one() + Expr::call(Func::Sign, vec![x]))
}

fn d(e: &Expr, s: Sym) -> Expr {
    if !e.depends_on(s) {
        return Expr::zero();
    }
    match e {
        Expr::Num(_) => Expr::zero(),
        Expr::Sym(t) => Expr::Num(if *t == s { 1.0 } else { 0.0 }),
        Expr::Add(ts) => Expr::Add(ts.iter().map(|t| d(t, s)).collect()),
        Expr::Mul(fs) => Expr::Add(
            (0..fs.len())
                .filter(|&i| fs[i].depends_on(s))
                .map(|i| {
                    let mut term: Vec<Expr> = fs.to_vec();
                    term[i] = d(&fs[i], s);
                    Expr::mul(term)
                })
                .collect(),
        ),
        Expr::Pow(b, x) if !x.depends_on(s) => Expr::mul(vec![
            (**x).clone(),
            Expr::pow((**b).clone(), (**x).clone() - Expr::one()),
            d(b, s),
        ]),
        Expr::Pow(b, x) => {
            // b^x · (x' ln b + x b'/b)
            let ln_b = Expr::call(Func::Log, vec![(**b).clone()]);
            e.clone()
                * (d(x, s) * ln_b
                    + Expr::mul(vec![(**x).clone(), d(b, s), Expr::recip((**b).clone())]))
        }
        Expr::Cmp(..) | Expr::And(_) | Expr::Or(_) | Expr::Not(_) => Expr::zero(),
        Expr::If(c, a, b) => Expr::if_then_else((**c).clone(), d(a, s), d(b, s)),
        Expr::Table(t, x) => match t.interpolation {
            Interpolation::Linear => Expr::Table(Rc::new(t.slopes()), x.clone()) * d(x, s),
            Interpolation::Steps => Expr::zero(),
        },
        Expr::Call(f, args) => {
            let a = args[0].clone();
            let da = d(&args[0], s);
            let sq = |x: Expr| Expr::pow(x, Expr::Num(2.0));
            match f {
                Func::Sin => Expr::call(Func::Cos, vec![a]) * da,
                Func::Cos => Expr::mul(vec![Expr::Num(-1.0), Expr::call(Func::Sin, vec![a]), da]),
                Func::Tan => da * Expr::recip(sq(Expr::call(Func::Cos, vec![a]))),
                Func::Asin | Func::Acos => {
                    let sign = if *f == Func::Asin { 1.0 } else { -1.0 };
                    let root = Expr::call(Func::Sqrt, vec![Expr::one() - sq(a)]);
                    Expr::mul(vec![Expr::Num(sign), da, Expr::recip(root)])
                }
                Func::Atan => da * Expr::recip(Expr::one() + sq(a)),
                Func::Atan2 => {
                    // d atan2(y, x) = (x y' - y x') / (x² + y²)
                    let (y, x) = (a, args[1].clone());
                    let dx = d(&args[1], s);
                    (x.clone() * da - y.clone() * dx) * Expr::recip(sq(x) + sq(y))
                }
                Func::Exp => e.clone() * da,
                Func::Log => da * Expr::recip(a),
                Func::Sqrt => Expr::mul(vec![Expr::Num(0.5), da, Expr::recip(e.clone())]),
                Func::Abs => Expr::call(Func::Sign, vec![a]) * da,
                Func::Min | Func::Max => {
                    let b = args[1].clone();
                    let db = d(&args[1], s);
                    let (wa, wb) = if *f == Func::Min {
                        (step(b.clone() - a.clone()), step(a - b))
                    } else {
                        (step(a.clone() - b.clone()), step(b - a))
                    };
                    wa * da + wb * db
                }
                Func::Sign | Func::Floor => Expr::zero(),
                Func::Log10 => da * Expr::recip(Expr::Num(std::f64::consts::LN_10) * a),
                Func::Sinh => Expr::call(Func::Cosh, vec![a]) * da,
                Func::Cosh => Expr::call(Func::Sinh, vec![a]) * da,
                // 1 − tanh², from the value itself
                Func::Tanh => (Expr::one() - sq(e.clone())) * da,
                Func::Asinh => da * Expr::recip(Expr::call(Func::Sqrt, vec![sq(a) + Expr::one()])),
                Func::Acosh => da * Expr::recip(Expr::call(Func::Sqrt, vec![sq(a) - Expr::one()])),
                Func::Atanh => da * Expr::recip(Expr::one() - sq(a)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of `e` in symbol 0 at `x` (other symbols fixed at `rest`).
    fn numeric(e: &Expr, x: f64, rest: &[f64]) -> f64 {
        let h = 1e-6 * x.abs().max(1.0);
        let at = |v: f64| {
            let mut vals = vec![v];
            vals.extend_from_slice(rest);
            e.eval(&vals)
        };
        (at(x + h) - at(x - h)) / (2.0 * h)
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let x = || Expr::Sym(Sym(0));
        let y = || Expr::Sym(Sym(1));
        let cases = vec![
            Expr::call(Func::Sin, vec![x()]) * Expr::pow(x(), Expr::Num(3.0)),
            Expr::call(Func::Exp, vec![x()]) / (x() + y()),
            Expr::call(Func::Atan2, vec![x(), y()]),
            Expr::call(Func::Sqrt, vec![Expr::one() + x() * x()]),
            Expr::pow(x(), y()),
            Expr::call(Func::Asin, vec![(Expr::Num(0.3) * x())]),
            Expr::call(Func::Tan, vec![x()]),
            Expr::call(Func::Log, vec![x()]),
            Expr::call(Func::Max, vec![x(), y()]),
            Expr::call(Func::Abs, vec![x()]) * x(),
        ];
        for e in cases {
            let de = diff(&e, Sym(0));
            for &(xv, yv) in &[(0.7, 1.3), (1.9, 0.4), (1.1, 2.5)] {
                let exact = de.eval(&[xv, yv]);
                let approx = numeric(&e, xv, &[yv]);
                assert!(
                    (exact - approx).abs() <= 1e-6 * approx.abs().max(1.0),
                    "d/dx of {e:?} at {xv}: {exact} vs {approx}"
                );
            }
        }
    }

    /// The shortcut for a symbol standing alone or as a factor of one term gives what
    /// differentiating and simplifying give, bit for bit, and stands aside elsewhere.
    #[test]
    fn a_linear_term_gives_its_coefficient_as_differentiating_would() {
        let s = |i: u32| Expr::Sym(Sym(i));
        let cases = [
            s(0),
            Expr::Num(-2.5) * s(0),
            s(0) - s(1) + Expr::Num(3.0),
            Expr::Num(0.1) * s(0) + Expr::Num(0.2) * s(1) - Expr::Num(1e300) * s(2),
            s(0) * s(1) + Expr::Num(4.0) * s(0),
            Expr::call(Func::Sin, vec![s(0)]) + Expr::Num(2.0) * s(0),
            s(0) / s(1) + s(1),
            Expr::Num(f64::NAN) * s(0) + s(1),
            // Parameters' products, as in a chain's rows: k·q − b·v/m.
            s(1) * s(0) - s(2) * s(0) * Expr::recip(s(1)),
            Expr::Num(-3.0) * s(1) * s(2) * s(0),
        ];
        let mut shortcuts = 0;
        for e in cases.iter().map(simplify) {
            for v in 0..3 {
                let slow = simplify(&d(&e, Sym(v)));
                shortcuts += usize::from(coefficient_of(&e, Sym(v)).is_some());
                let fast = diff(&e, Sym(v));
                assert_eq!(fast, slow, "d/d{v} of {e:?}");
                if let (Some(a), Some(b)) = (fast.as_num(), slow.as_num()) {
                    assert_eq!(a.to_bits(), b.to_bits(), "d/d{v} of {e:?}");
                }
            }
        }
        // 1 + 1 + 2 + 3 for the sums of linear terms, 1 (x1) + 0 + 1 (x0) + 2 (the NaN) for
        // the next, 1 (x2) in the chain's row and 3 in the product of all three; none
        // where the symbol is also in another term, a call or a power.
        assert_eq!(shortcuts, 15);
    }

    #[test]
    fn constants_differentiate_to_zero() {
        let e = (Expr::Sym(Sym(1))) * Expr::Num(4.0);
        assert_eq!(diff(&e, Sym(0)), Expr::zero());
    }
}
