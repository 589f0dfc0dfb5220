//! Symbolic expressions: a canonical simplifier, substitution, differentiation, printing
//! and evaluation. Symbols are opaque indices; callers give them meaning and names.

mod diff;
mod expr;
mod invert;
mod linear;
mod print;
mod sign;
mod simplify;
mod table;
mod tidy;

pub use diff::{diff, solve_linear};
pub use expr::{CmpOp, Expr, Func, Node, Nodes, Sym};
pub use invert::invert;
pub use linear::{solve_linear_system, Unsolvable};
pub use print::{format_number, sympy_id, Printer};
pub use sign::{sign, vanishing_divisor, Sign};
pub use simplify::{simplify, simplify_substituted};
pub use table::{Interpolation, Table};
pub use tidy::tidy;
