//! Symbolic solution of linear systems, by Gaussian elimination on expressions.

use super::diff::diff;
use super::expr::{Expr, Sym};
use super::simplify::{simplify, simplify_substituted};

/// Why a system could not be solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unsolvable {
    /// Some equation is not linear in the unknowns.
    Nonlinear,
    /// The equations do not determine the unknowns.
    Singular,
}

/// Solves `equations[i] = 0` for `unknowns`, when every equation is linear in them (its
/// coefficients may be any expressions in other symbols).
pub fn solve_linear_system(unknowns: &[Sym], equations: &[Expr]) -> Result<Vec<Expr>, Unsolvable> {
    let k = unknowns.len();
    if equations.len() != k {
        return Err(Unsolvable::Singular);
    }
    let zero_all = |e: &Expr| simplify_substituted(e, &|s| unknowns.contains(&s).then(Expr::zero));
    // Rows [a_0 … a_{k-1} | b] of a·u = b.
    let mut rows: Vec<Vec<Expr>> = Vec::with_capacity(k);
    for eq in equations {
        let mut row = Vec::with_capacity(k + 1);
        for &u in unknowns {
            let a = diff(eq, u);
            if unknowns.iter().any(|&v| a.depends_on(v)) {
                return Err(Unsolvable::Nonlinear);
            }
            row.push(a);
        }
        row.push(simplify(&-zero_all(eq)));
        rows.push(row);
    }
    for col in 0..k {
        let pivot = (col..k)
            .find(|&r| !rows[r][col].is_zero())
            .ok_or(Unsolvable::Singular)?;
        rows.swap(col, pivot);
        for r in col + 1..k {
            if rows[r][col].is_zero() {
                continue;
            }
            let (above, below) = rows.split_at_mut(r);
            let (pivot_row, row) = (&above[col], &mut below[0]);
            let factor = simplify(&(row[col].clone() / pivot_row[col].clone()));
            for (x, p) in row.iter_mut().zip(pivot_row).skip(col) {
                *x = simplify(&(x.clone() - factor.clone() * p.clone()));
            }
        }
    }
    let mut solution = vec![Expr::zero(); k];
    for row in (0..k).rev() {
        let mut rest = rows[row][k].clone();
        for c in row + 1..k {
            rest = rest - rows[row][c].clone() * solution[c].clone();
        }
        solution[row] = simplify(&(rest / rows[row][row].clone()));
    }
    Ok(solution)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(i: u32) -> Expr {
        Expr::Sym(Sym(i))
    }

    #[test]
    fn solves_a_symbolic_two_by_two_system() {
        // x + y = a, x - b*y = 0  =>  y = a/(1 + b), x = a*b/(1 + b)
        let (x, y, a, b) = (Sym(0), Sym(1), s(2), s(3));
        let eqs = [s(0) + s(1) - a.clone(), s(0) - b.clone() * s(1)];
        let sol = solve_linear_system(&[x, y], &eqs).expect("linear");
        for (av, bv) in [(2.0, 3.0), (-1.5, 0.25)] {
            let values = [0.0, 0.0, av, bv];
            assert!((sol[1].eval(&values) - av / (1.0 + bv)).abs() < 1e-12);
            assert!((sol[0].eval(&values) - av * bv / (1.0 + bv)).abs() < 1e-12);
        }
    }

    #[test]
    fn nonlinear_and_singular_systems_are_refused() {
        let (x, y) = (Sym(0), Sym(1));
        assert_eq!(
            solve_linear_system(&[x], &[s(0) * s(0) - s(2)]),
            Err(Unsolvable::Nonlinear)
        );
        assert_eq!(
            solve_linear_system(&[x, y], &[s(0) + s(1), s(0) + s(1) - s(2)]),
            Err(Unsolvable::Singular)
        );
    }
}
