//! Solving `law(s) = target` for `s` where the law is a one-to-one function of `s`: linear
//! laws, and compositions of invertible functions with constant coefficients (a quadratic
//! orifice `K·f·|f|`, a diode's `exp`, a cubic spring). What is not recognised is left to
//! the caller (kept implicit, for IDA).

use super::diff::solve_linear;
use super::expr::{Expr, Func, Sym};
use super::simplify::simplify;

/// `s` such that `law = target`, when this module can find it.
pub fn invert(law: &Expr, s: Sym, target: Expr) -> Option<Expr> {
    if let Some((a, c)) = solve_linear(law, s) {
        return Some(simplify(&((target - c) / a)));
    }
    go(&simplify(law), s, target).map(|x| simplify(&x))
}

fn go(law: &Expr, s: Sym, target: Expr) -> Option<Expr> {
    let signed_root = |x: Expr, k: f64| {
        Expr::call(Func::Sign, vec![x.clone()])
            * Expr::pow(Expr::call(Func::Abs, vec![x]), Expr::Num(1.0 / k))
    };
    match law {
        Expr::Sym(t) if *t == s => Some(target),
        Expr::Add(terms) => {
            let (with, without): (Vec<&Expr>, Vec<&Expr>) =
                terms.iter().partition(|t| t.depends_on(s));
            let [inner] = with[..] else { return None };
            let rest = Expr::add(without.into_iter().cloned().collect());
            go(inner, s, target - rest)
        }
        Expr::Mul(factors) => {
            let (with, without): (Vec<&Expr>, Vec<&Expr>) =
                factors.iter().partition(|f| f.depends_on(s));
            let scale = Expr::mul(without.into_iter().cloned().collect());
            let target = target / scale;
            match with[..] {
                [inner] => go(inner, s, target),
                // u·|u| = x  ⇔  u = sign(x)·√|x|
                [a, b] => {
                    let u = match (a, b) {
                        (u, Expr::Call(Func::Abs, v)) | (Expr::Call(Func::Abs, v), u)
                            if v[0] == *u =>
                        {
                            u
                        }
                        _ => return None,
                    };
                    go(u, s, signed_root(target, 2.0))
                }
                _ => None,
            }
        }
        Expr::Pow(base, k) if !k.depends_on(s) => {
            let k = k.as_num()?;
            // Odd integer powers are one-to-one on the whole line.
            if k.fract() == 0.0 && k.abs() >= 1.0 && (k as i64) % 2 != 0 {
                go(base, s, signed_root(target, k))
            } else {
                None
            }
        }
        Expr::Call(f, args) if args.len() == 1 => {
            let inverse = match f {
                Func::Exp => Func::Log,
                Func::Log => Func::Exp,
                Func::Sinh => Func::Asinh,
                Func::Asinh => Func::Sinh,
                Func::Tanh => Func::Atanh,
                Func::Atanh => Func::Tanh,
                _ => return None,
            };
            go(&args[0], s, Expr::call(inverse, vec![target]))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(i: u32) -> Expr {
        Expr::Sym(Sym(i))
    }

    /// The inverse, put back into the law, gives the target at several points.
    fn check(law: Expr, points: &[f64]) {
        let x = invert(&law, Sym(0), s(1)).unwrap_or_else(|| panic!("{law:?} not inverted"));
        assert!(!x.depends_on(Sym(0)));
        for &target in points {
            let own = x.eval(&[f64::NAN, target, 3.0]);
            let back = law.eval(&[own, target, 3.0]);
            assert!(
                (back - target).abs() <= 1e-12 * target.abs().max(1.0),
                "{law:?} at {target}: {back}"
            );
        }
    }

    #[test]
    fn invertible_laws() {
        let abs = |x: Expr| Expr::call(Func::Abs, vec![x]);
        let points = [-7.5, -1.0, 0.0, 0.25, 4.0];
        check(Expr::Num(2e3) * s(0) * abs(s(0)), &points);
        check(s(2) * s(0) * abs(s(0)) + Expr::Num(1.0), &points);
        check(Expr::pow(s(0), Expr::Num(3.0)) * s(2), &points);
        check(Expr::call(Func::Sinh, vec![s(0) / s(2)]), &points);
        let positive = [0.5, 1.0, 20.0];
        check(
            Expr::Num(1e-12) * (Expr::call(Func::Exp, vec![s(0) * Expr::Num(40.0)]) - Expr::one()),
            &positive,
        );
    }

    #[test]
    fn laws_that_are_not_one_to_one_are_left() {
        for law in [
            Expr::pow(s(0), Expr::Num(2.0)),
            s(0) * abs_of(s(2)) + Expr::pow(s(0), Expr::Num(3.0)),
            Expr::call(Func::Sin, vec![s(0)]),
        ] {
            assert!(invert(&law, Sym(0), s(1)).is_none(), "{law:?}");
        }
    }

    fn abs_of(x: Expr) -> Expr {
        Expr::call(Func::Abs, vec![x])
    }
}
