//! Symbolic expressions: a canonical simplifier, substitution, differentiation, printing
//! and evaluation. Symbols are opaque indices; callers give them meaning and names.

mod diff;
mod expr;
mod print;
mod simplify;

pub use diff::diff;
pub use expr::{Expr, Func, Sym};
pub use print::{format_number, Printer};
pub use simplify::simplify;
