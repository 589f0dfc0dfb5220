//! Symbolic differentiation. The result is simplified.

use super::expr::{Expr, Func, Sym};
use super::simplify::simplify;

/// d e / d s, simplified.
pub fn diff(e: &Expr, s: Sym) -> Expr {
    simplify(&d(e, s))
}

/// Heaviside step, (1 + sign x)/2: the derivative weight of `min` and `max`.
fn step(x: Expr) -> Expr {
    Expr::mul(
        Expr::Num(0.5),
        Expr::add(Expr::one(), Expr::call(Func::Sign, vec![x])),
    )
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
                    let mut term: Vec<Expr> = fs.clone();
                    term[i] = d(&fs[i], s);
                    Expr::Mul(term)
                })
                .collect(),
        ),
        Expr::Pow(b, x) if !x.depends_on(s) => Expr::Mul(vec![
            (**x).clone(),
            Expr::pow((**b).clone(), Expr::sub((**x).clone(), Expr::one())),
            d(b, s),
        ]),
        Expr::Pow(b, x) => {
            // b^x · (x' ln b + x b'/b)
            let ln_b = Expr::call(Func::Log, vec![(**b).clone()]);
            Expr::mul(
                e.clone(),
                Expr::add(
                    Expr::mul(d(x, s), ln_b),
                    Expr::Mul(vec![(**x).clone(), d(b, s), Expr::recip((**b).clone())]),
                ),
            )
        }
        Expr::Call(f, args) => {
            let a = args[0].clone();
            let da = d(&args[0], s);
            let sq = |x: Expr| Expr::pow(x, Expr::Num(2.0));
            match f {
                Func::Sin => Expr::mul(Expr::call(Func::Cos, vec![a]), da),
                Func::Cos => Expr::Mul(vec![Expr::Num(-1.0), Expr::call(Func::Sin, vec![a]), da]),
                Func::Tan => Expr::mul(da, Expr::recip(sq(Expr::call(Func::Cos, vec![a])))),
                Func::Asin | Func::Acos => {
                    let sign = if *f == Func::Asin { 1.0 } else { -1.0 };
                    let root = Expr::call(Func::Sqrt, vec![Expr::sub(Expr::one(), sq(a))]);
                    Expr::Mul(vec![Expr::Num(sign), da, Expr::recip(root)])
                }
                Func::Atan => Expr::mul(da, Expr::recip(Expr::add(Expr::one(), sq(a)))),
                Func::Atan2 => {
                    // d atan2(y, x) = (x y' - y x') / (x² + y²)
                    let (y, x) = (a, args[1].clone());
                    let dx = d(&args[1], s);
                    Expr::mul(
                        Expr::sub(Expr::mul(x.clone(), da), Expr::mul(y.clone(), dx)),
                        Expr::recip(Expr::add(sq(x), sq(y))),
                    )
                }
                Func::Exp => Expr::mul(e.clone(), da),
                Func::Log => Expr::mul(da, Expr::recip(a)),
                Func::Sqrt => Expr::Mul(vec![Expr::Num(0.5), da, Expr::recip(e.clone())]),
                Func::Abs => Expr::mul(Expr::call(Func::Sign, vec![a]), da),
                Func::Min | Func::Max => {
                    let b = args[1].clone();
                    let db = d(&args[1], s);
                    let (wa, wb) = if *f == Func::Min {
                        (step(Expr::sub(b.clone(), a.clone())), step(Expr::sub(a, b)))
                    } else {
                        (step(Expr::sub(a.clone(), b.clone())), step(Expr::sub(b, a)))
                    };
                    Expr::add(Expr::mul(wa, da), Expr::mul(wb, db))
                }
                Func::Sign => Expr::zero(),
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
            Expr::mul(
                Expr::call(Func::Sin, vec![x()]),
                Expr::pow(x(), Expr::Num(3.0)),
            ),
            Expr::div(Expr::call(Func::Exp, vec![x()]), Expr::add(x(), y())),
            Expr::call(Func::Atan2, vec![x(), y()]),
            Expr::call(
                Func::Sqrt,
                vec![Expr::add(Expr::one(), Expr::mul(x(), x()))],
            ),
            Expr::pow(x(), y()),
            Expr::call(Func::Asin, vec![Expr::mul(Expr::Num(0.3), x())]),
            Expr::call(Func::Tan, vec![x()]),
            Expr::call(Func::Log, vec![x()]),
            Expr::call(Func::Max, vec![x(), y()]),
            Expr::mul(Expr::call(Func::Abs, vec![x()]), x()),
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

    #[test]
    fn constants_differentiate_to_zero() {
        let e = Expr::mul(Expr::Sym(Sym(1)), Expr::Num(4.0));
        assert_eq!(diff(&e, Sym(0)), Expr::zero());
    }
}
